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
//   Halpe-26     AlphaPose's body (https://github.com/Fang-Haoshu/Halpe-FullBody,
//                "Keypoints format"): 0-16 as COCO-17, 17 head (unused: the
//                armature has no head-top point), 18 neck -> neck, 19 hip ->
//                midhip, 20/21 l/r big toe, 22/23 l/r small toe, 24/25 l/r
//                heel to the same points.
//   COCO-WholeBody 133 points (https://github.com/jin-s13/COCO-WholeBody;
//                what RTMPose/RTMW and DWPose give): 0-16 as COCO-17; feet
//                17-22 l big toe, l small toe, l heel, r big toe, r small toe,
//                r heel; face 23-90 (unused); left hand 91-111 and right hand
//                112-132 in OpenPose hand order, mapped as OpenPose hands.
//                Neck and midhip derived as for COCO-17.
//   MediaPipe-33 MediaPipe Pose / BlazePose landmarks
//                (https://ai.google.dev/edge/mediapipe/solutions/vision/pose_landmarker,
//                "Pose landmarker model"): 0 nose, 2/5 l/r eye, 7/8 l/r ear,
//                11-16 l/r shoulder, elbow, wrist, 23-28 l/r hip, knee, ankle,
//                29/30 l/r heel -> heels, 31/32 l/r foot index -> big toes.
//                Unused: inner/outer eye corners (1 3 4 6), mouth (9 10) and
//                the single pinky/index/thumb knuckles (17-22), which are not
//                the armature's hand points. Neck and midhip derived as for
//                COCO-17. Its visibility score is the confidence.
//   Internal     57 (x, y, confidence) triplets in pixels, in internal order.
// The tables are in keypoints.cpp (kLayouts); MocapNET's own CSV names are
// mapped in keypoint_io.cpp (kCsvBodyNames, kMocapNetJointNames).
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
// The smallest threshold the command lines and requests accept (0 would count OpenPose's (0, 0, 0) as seen).
inline constexpr double kMinConfidenceThreshold = 1e-6;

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
//
// xyv is what the networks read (nsdm.h): visibility is 0 or 1, as they were
// trained. The detector's confidence of each visible point travels beside
// it, for the refinement's weights (refine.h): ToInternal keeps the
// detector's value (a derived point takes the lower of its two sources'),
// points made without one (renders, tests) have 1. Invisible points have 0.
struct Keypoints2D {
  std::array<float, keypoints::kInputSize> xyv{};
  std::array<float, keypoints::kPointCount> confidences{};

  float u(int p) const { return xyv[3 * p]; }
  float v(int p) const { return xyv[3 * p + 1]; }
  bool visible(int p) const { return xyv[3 * p + 2] != 0.0f; }
  // The detector's confidence of a visible point, in (0, 1]; 0 if not visible.
  float confidence(int p) const { return visible(p) ? confidences[p] : 0.0f; }
  // `confidence` in (0, 1]: the point is visible.
  void Set(int p, float u, float v, float confidence = 1.0f) {
    xyv[3 * p] = u;
    xyv[3 * p + 1] = v;
    xyv[3 * p + 2] = 1.0f;
    confidences[p] = confidence;
  }
  void Hide(int p) { xyv[3 * p] = xyv[3 * p + 1] = xyv[3 * p + 2] = confidences[p] = 0.0f; }
  int VisibleCount() const;
};

enum class KeypointFormat { kBody25, kCoco18, kCoco17, kInternal, kHalpe26, kCocoWholeBody, kMediaPipe33 };
// "body25", "coco18", "coco17", "internal", "halpe26", "coco-wholebody", "mediapipe33".
std::string_view KeypointFormatName(KeypointFormat format);
bool ParseKeypointFormat(std::string_view name, KeypointFormat* format);
// Every format name, comma-separated and quoted, for messages.
std::string KeypointFormatNames();
// The sizes that tell formats apart, for messages: with 3 values per point
// "75 (body25), 54 (coco18), ... or 99 (mediapipe33)", with 1 the point counts.
std::string KeypointFormatSizes(int values_per_point);
// Number of body points a format carries (25, 18, 17, 57, 26, 133, 33).
int KeypointFormatPoints(KeypointFormat format);
// The format whose body has `points` points; false if none has.
bool KeypointFormatForPoints(int points, KeypointFormat* format);
// Whether a format carries its own hand points among its body points
// (internal, COCO-WholeBody), so separate OpenPose hand arrays must be empty.
bool KeypointFormatHasHands(KeypointFormat format);

// The internal points a detector layout provides: the points its table maps
// to, the points derived from them (neck, midhip), and with `hands` the 32
// hand points of separate OpenPose hand arrays (formats that take them).
// `mocapnet eval --layout` hides every other point.
using PointMask = std::array<bool, keypoints::kPointCount>;
PointMask LayoutPoints(KeypointFormat format, bool hands);
// Layout names of `mocapnet eval --layout`: a format name, or "body25-hands"
// (BODY25 with OpenPose hands). False for an unknown name.
bool ParseLayout(std::string_view name, KeypointFormat* format, bool* hands);
// Hides the points `mask` leaves out.
void ApplyPointMask(const PointMask& mask, Keypoints2D* points);

// How a file's or request's x and y are given. Auto decides from the values
// (ResolveCoordinates); normalized values are fractions of the frame's width
// and height ([0, 1] inside the frame), pixels are pixels.
enum class Coordinates { kAuto, kNormalized, kPixels };
// "auto", "normalized", "pixels".
std::string_view CoordinatesName(Coordinates coordinates);
bool ParseCoordinates(std::string_view name, Coordinates* coordinates);
// Coordinates in [-1, 2] on both axes count as normalized under auto: a
// normalized point may lie outside the frame (detectors extrapolate limbs),
// but a pixel file whose every point lies within 2 pixels of the top-left
// corner is no person anyone filmed.
inline constexpr float kNormalizedMin = -1.0f, kNormalizedMax = 2.0f;

struct DetectedPerson;
// The rule, for all the people of one input (a file, a directory, a
// request) at once so it cannot flip from frame to frame: an explicit
// choice is kept; auto gives normalized when every x and y of every point
// (visible or not) lies in [kNormalizedMin, kNormalizedMax], pixels
// otherwise. MocapNET's CSVs are normalized by convention and their
// out-of-frame points (e.g. -0.07, 1.03) stay well inside that range.
// Non-finite values are left for ToInternal to refuse; they do not count.
Coordinates ResolveCoordinates(Coordinates requested, const std::vector<const DetectedPerson*>& people);
// Multiplies x by width and y by height (normalized -> pixels).
void NormalizedToPixels(int width, int height, DetectedPerson* person);

// A detector's output for one person, in pixels: (x, y, confidence) triplets.
struct DetectedPerson {
  KeypointFormat format = KeypointFormat::kBody25;
  std::vector<float> body;        // 3 * KeypointFormatPoints(format) values
  std::vector<float> left_hand;   // empty, or 3 * 21 values (OpenPose hand order);
  std::vector<float> right_hand;  // always empty when KeypointFormatHasHands(format)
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
// each visible point with its confidence and (0, 0, 0) for the others. Hand points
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
