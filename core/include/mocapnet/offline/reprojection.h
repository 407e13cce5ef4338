// Reprojection of a motion onto the 2D keypoints it was estimated from: how
// far the projected skeleton sits from what the detector saw, in units of
// the keypoints' torso length (so a far, small person and a near one compare).
//
// Per frame, for each visible keypoint p (the internal points, keypoints.h)
// the observable point P_p of the canonical row (observable_points.h) is
// projected with the caller's camera (camera.h) to pi_p, in pixels, and
//   raw    = |pi_p - k_p| / T
//   fitted = |s R pi_p + t - k_p| / T
// with k_p the keypoint in pixels, T the keypoints' 2D distance from neck to
// midhip, and (s, R, t) the 2D similarity (scale, rotation, translation)
// that best maps the frame's projected points onto its keypoints in least
// squares (Umeyama), over the visible body points (0-24: a hand's 16
// points sit close together and would outweigh the body). "raw" includes the root's
// placement (its depth shows as scale, its position as shift); "fitted"
// measures the pose alone.
//
// Groups (means over the frame's visible points of each): torso = neck,
// shoulders, midhip and hips; elbows; hands = wrists; knees; feet = ankles;
// all = every visible point (head, toes and hand points included); body =
// the body points (0-24); fingers = the hand points but the wrists (what a
// hand adds to the body's). Per point, too: the mean distances and the mean
// signed offset of the projection from the keypoint (x right, y down).
// A frame is measured only when neck and midhip are visible and apart
// (T > 1 px), at least 3 body points are visible and every visible point of the
// pose is in front of the camera.
//
// Thread safety: plain values and pure functions.
#pragma once

#include <array>
#include <span>
#include <string>
#include <string_view>

#include "mocapnet/armature.h"
#include "mocapnet/camera.h"
#include "mocapnet/keypoints.h"

namespace mocapnet {

enum ReprojectionGroup : int { kReprojectTorso, kReprojectElbows, kReprojectHands, kReprojectKnees, kReprojectFeet,
                               kReprojectAll, kReprojectBody, kReprojectFingers, kReprojectionGroups };
// "torso", "elbows", "hands", "knees", "feet", "all", "body", "fingers".
std::string_view ReprojectionGroupName(int group);

// One frame, or the mean over frames: fractions of the torso length per
// group; a group without a visible point in the frame has count 0.
struct Reprojection {
  std::array<double, kReprojectionGroups> raw{}, fitted{};
  std::array<int, kReprojectionGroups> count{};  // frames (a mean) or points (one frame) in each group
  // Per internal point: distances, signed raw offset (projection - keypoint), and
  // the frames it was visible in (0 or 1 for one frame).
  std::array<double, keypoints::kPointCount> point_raw{}, point_fitted{}, point_dx{}, point_dy{};
  std::array<int, keypoints::kPointCount> point_count{};
};

// Whether the frame could be measured (see above); `out` is set only then.
bool MeasureReprojection(const double* canonical_row, const Keypoints2D& points, const Camera& camera,
                         Reprojection* out);

// Accumulates frames: each group's mean over the frames that had it.
class ReprojectionMean {
 public:
  void Add(const Reprojection& frame);
  int frames() const { return frames_; }
  Reprojection Mean() const;

 private:
  Reprojection sum_;
  int frames_ = 0;
};

}  // namespace mocapnet
