// 2D keypoints: the internal input format and the detector formats mapped
// into it.
//
// The internal format is the set of 57 observable points of the canonical
// armature, as (u, v, visibility) triplets (171 values):
//   0-24   the body, in OpenPose BODY25 order (0 nose, 1 neck, 2 rshoulder,
//          3 relbow, 4 rwrist, 5 lshoulder, 6 lelbow, 7 lwrist, 8 midhip,
//          9 rhip, 10 rknee, 11 rankle, 12 lhip, 13 lknee, 14 lankle, 15 reye,
//          16 leye, 17 rear, 18 lear, 19 lbigtoe, 20 lsmalltoe, 21 lheel,
//          22 rbigtoe, 23 rsmalltoe, 24 rheel);
//   25-40  the left hand, 41-56 the right hand, each as: wrist, thumb1,
//          thumb2, thumb end, index1, index2, index end, mid1, mid2, mid end,
//          ring1, ring2, ring end, pinky1, pinky2, pinky end (the armature's
//          two bones per finger and their end sites).
// Normalization: u = (x - cx) / fx, v = (y - cy) / fy with the camera of the
// frame (Camera::ForFrame by default), i.e. normalized camera coordinates:
// isotropic (so any frame size and aspect ratio, portrait included, gives the
// same shape) and independent of the image resolution. A point that is not
// visible is stored as (0, 0, 0).
//
// Mapping from detector formats (DetectedPerson -> Keypoints2D):
//   BODY25       body points 0-24 one to one.
//   OpenPose hands (21 points: 0 wrist, 1-4 thumb CMC MCP IP tip, 5-8 index
//                MCP PIP DIP tip, 9-12 middle, 13-16 ring, 17-20 little):
//                wrist <- 0; thumb1, thumb2, thumb end <- 1, 2, 3;
//                finger1, finger2, finger end <- MCP, PIP, DIP (5 6 7,
//                9 10 11, 13 14 15, 17 18 19). The armature's fingers are two
//                bones long, so OpenPose's finger tips (4 8 12 16 20) are unused.
//   COCO-18      nose, neck, shoulders, elbows, wrists, hips, knees, ankles,
//                eyes and ears to the same body points; midhip is derived as
//                the midpoint of rhip and lhip; toes and heels are not visible.
//   COCO-17      as COCO-18 (left first in its order); neck is derived as the
//                midpoint of the shoulders and midhip as that of the hips.
//   Internal     57 (x, y, confidence) triplets in pixels, in internal order.
// A derived point is visible only when both of its sources are.
// A source point is visible when its confidence >= the threshold
// (kDefaultConfidenceThreshold unless the caller sets another).
//
// Thread safety: plain values and pure functions.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "mocapnet/camera.h"
#include "mocapnet/kinematics.h"
#include "mocapnet/status.h"

namespace mocapnet {

namespace keypoints {
inline constexpr int kBodyPoints = 25;
inline constexpr int kHandPoints = 16;
inline constexpr int kLeftHandFirst = kBodyPoints;
inline constexpr int kRightHandFirst = kBodyPoints + kHandPoints;
inline constexpr int kPointCount = kBodyPoints + 2 * kHandPoints;  // 57
inline constexpr int kInputSize = 3 * kPointCount;                 // 171
inline constexpr int kOpenPoseHandPoints = 21;
inline constexpr float kDefaultConfidenceThreshold = 0.1f;

// Body point indices (BODY25 order).
enum Body : int {
  kNose, kNeck, kRShoulder, kRElbow, kRWrist, kLShoulder, kLElbow, kLWrist, kMidHip,
  kRHip, kRKnee, kRAnkle, kLHip, kLKnee, kLAnkle, kREye, kLEye, kREar, kLEar,
  kLBigToe, kLSmallToe, kLHeel, kRBigToe, kRSmallToe, kRHeel,
};

// "nose", "lhand.thumb1", ... (stable names used in files and messages).
std::string_view PointName(int point);
}  // namespace keypoints

// The internal 2D input of one person in one frame.
struct Keypoints2D {
  std::array<float, keypoints::kInputSize> xyv{};

  float u(int p) const { return xyv[3 * p]; }
  float v(int p) const { return xyv[3 * p + 1]; }
  bool visible(int p) const { return xyv[3 * p + 2] != 0.0f; }
  void Set(int p, float u, float v) { xyv[3 * p] = u; xyv[3 * p + 1] = v; xyv[3 * p + 2] = 1.0f; }
  void Hide(int p) { xyv[3 * p] = xyv[3 * p + 1] = xyv[3 * p + 2] = 0.0f; }
  int VisibleCount() const;
};

enum class KeypointFormat { kBody25, kCoco18, kCoco17, kInternal };
// "body25", "coco18", "coco17", "internal".
std::string_view KeypointFormatName(KeypointFormat format);
bool ParseKeypointFormat(std::string_view name, KeypointFormat* format);
// Number of body points a format carries (25, 18, 17, 57).
int KeypointFormatPoints(KeypointFormat format);

// A detector's output for one person, in pixels: (x, y, confidence) triplets.
struct DetectedPerson {
  KeypointFormat format = KeypointFormat::kBody25;
  std::vector<float> body;        // 3 * KeypointFormatPoints(format) values
  std::vector<float> left_hand;   // empty, or 3 * 21 values (OpenPose hand order)
  std::vector<float> right_hand;  // empty, or 3 * 21 values
  // The detector's identity of this person across frames (OpenPose
  // "person_id", the CSV "skeletonID"), >= 0; -1 when it gives none.
  // Used by tracking.h.
  int detector_id = -1;
};

// Maps a detection into the internal format. Rejects wrong value counts,
// non-finite values and confidences outside [0, 1] with an error naming the
// field ("body point 7 (lwrist) x is NaN"); `where` prefixes the message
// (e.g. "clip.json person 0").
Result<Keypoints2D> ToInternal(const DetectedPerson& person, const Camera& camera,
                               float confidence_threshold = keypoints::kDefaultConfidenceThreshold,
                               const std::string& where = "keypoints");

// The inverse for writing files: BODY25 body and OpenPose hands in pixels,
// confidence 1 for visible points and (0, 0, 0) for the others. Hand points
// the internal format does not carry (the finger tips) are written invisible.
DetectedPerson ToBody25(const Keypoints2D& points, const Camera& camera);

// The 3D position of every observable point, from a forward-kinematics pose
// of the canonical armature. Most points are joints or end sites; midhip and
// neck are midpoints (of the thighs and of the shoulders, as detectors
// define them), and nose, ears, small toes and heels are fixed offsets in the
// head's and feet's frames (estimates from human proportions, documented in
// observable_points.cpp).
std::array<Eigen::Vector3d, keypoints::kPointCount> ObservablePoints(const JointTransforms& canonical_pose);

}  // namespace mocapnet
