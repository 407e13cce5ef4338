// The floor of a sequence: the camera's pitch, roll and height above the
// floor learnt from the estimated motion, the motion re-expressed upright
// with the floor at Y = 0, and foot contact with foot locking.
//
// Frames. The estimator's motion lives in the camera's BVH frame (camera.h:
// camera at the origin looking along +Z, Y up in the image). A camera
// mounted `height_mm` above the floor, pitched down by `pitch_degrees` and
// rolled by `roll_degrees` about its viewing axis sees a world point w (Y up,
// floor at Y = 0, the camera above the origin) at
//     c = R^T (w - (0, height_mm, 0)),   R = Rx(pitch) * Rz(roll)
// (R = UprightRotation(mount); Rx, Rz as kinematics.h's AxisRotation), so the
// true up direction in the camera's BVH frame is R^T (0, 1, 0).
//
// Estimate (EstimateFloor). The lowest point of each foot (the lower of the
// ankle and the toe end site, "sole" below) is tracked over the sequence.
// Starting from the body's mean up direction (hip to neck), a few rounds of:
// detect contacts (DetectContacts: low and slow) under the current up, then
// fit a plane to the contact soles by iteratively reweighted least squares
// (Huber, kFloorHuberMm below the plane and kFloorHuberAboveMm above it: a
// foot rises above the floor, never into it), its normal held near the body's up by a prior
// worth kFloorPriorSpreadMm of spread (so a performer standing in one spot,
// whose soles do not span a plane, gets the body's up). Pitch and roll come
// from the plane's normal, the height from its distance to the camera.
//
// Upright (ToUpright): every row is mapped by R and lifted by the height, so
// the soles in contact lie at Y = 0; then shifted horizontally so that the
// first row's root is above the origin. The heading is kept: world +Z is
// the camera's viewing direction projected onto the floor, so a performer
// with their back to the camera still has zero Y rotation, as in the camera
// frame output.
//
// Contact (DetectContacts): a foot is planted while its sole is low (within
// kContactHeightMm of the floor) and slow (horizontal speed under
// kContactSpeedMmPerSecond); it is released only once it is clearly high or
// fast (kReleaseHeightMm, kReleaseSpeedMmPerSecond: hysteresis), and
// contacts shorter than kMinContactFrames are dropped, so contacts do not
// flicker.
//
// Locking (LockFeet): in each contact the ankle is held at one place (its
// mean over the contact, lowered so the sole touches Y = 0), blended in and
// out over the first and last kLockBlendFrames frames of the contact (where
// the foot is already slow) so there is no pop; the leg
// (thigh and shin) reaches it by analytic two-bone inverse kinematics, the
// foot keeps its world orientation, and the root is lowered when the ankle
// is out of the leg's reach (spread over kLockBlendFrames rows either side,
// so the body never drops in one frame).
//
// Single frames have no sequence to learn a floor from: they stay in the
// camera frame.
//
// Thread safety: pure functions on plain values.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "mocapnet/bvh.h"
#include "mocapnet/status.h"

namespace mocapnet {

struct CameraMount {
  double pitch_degrees = 0;  // > 0: looking down
  double roll_degrees = 0;   // about the viewing axis (Z of the camera's BVH frame)
  double height_mm = 0;      // above the floor
};

// The camera-frame-to-world rotation R of the header (no height).
Eigen::Matrix3d UprightRotation(const CameraMount& mount);
// The pitch and roll whose R^T (0, 1, 0) is `up` (camera BVH frame, any
// length > 0); height left 0.
CameraMount MountFromUp(const Eigen::Vector3d& up);
// Checks outside values: pitch and roll in [-89, 89] degrees, height in
// [0, 100000] mm, all finite; the message names the field.
Status ValidateCameraMount(const CameraMount& mount);

inline constexpr double kContactHeightMm = 60;
inline constexpr double kReleaseHeightMm = 100;
inline constexpr double kContactSpeedMmPerSecond = 400;
inline constexpr double kReleaseSpeedMmPerSecond = 700;
inline constexpr int kMinContactFrames = 3;
inline constexpr int kLockBlendFrames = 3;
inline constexpr double kFloorHuberMm = 30;       // below the plane
inline constexpr double kFloorHuberAboveMm = 10;  // above it
inline constexpr double kFloorPriorSpreadMm = 150;

// Per frame and foot (0 left, 1 right): the sole's height above the floor
// and its horizontal speed, from which contacts are detected.
struct FootTrack {
  std::vector<std::array<double, 2>> height_mm;
  std::vector<std::array<double, 2>> speed_mm_per_s;
};
// The contact flags of a foot track, with the hysteresis of the header.
std::vector<std::array<bool, 2>> DetectContacts(const FootTrack& track);

// The heights and speeds of both soles of `motion` (every row, the
// canonical armature) measured along `up` from the plane up . p = floor_level.
FootTrack TrackFeet(const Motion& motion, const Eigen::Vector3d& up, double floor_level, double fps);

struct FloorEstimate {
  CameraMount mount;
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();  // the floor's normal in the camera BVH frame
  int contact_frames = 0;  // foot-frames the plane was fitted to (0: the body's up and lowest soles only)
};

// The floor under `motion` (camera BVH frame, canonical armature, every
// row a frame: no T-pose row). A motion without rows gives the untilted
// camera at height 0.
FloorEstimate EstimateFloor(const Motion& motion, double fps);

// The motion upright (see the header), every row; the horizontal origin
// is under the root of `origin_row` (a motion row) if given, else of row 0.
Motion ToUpright(const Motion& motion, const FloorEstimate& floor, const double* origin_row = nullptr);

// The inverse: an upright world motion (floor at Y = 0) as the camera on
// `mount`, above the world origin, sees it (camera BVH frame), every row.
Motion ToCameraFrame(const Motion& upright, const CameraMount& mount);

// Locks the planted feet of an upright motion (every row a frame) in place
// (see the header). Returns the contacts found, per row and foot.
std::vector<std::array<bool, 2>> LockFeet(Motion* upright, double fps);

// EstimateFloor, ToUpright and LockFeet in one: what `--floor on` does to a
// sequence's complete motion (MotionAssembler::Finish: its first row is the
// T-pose, which is put standing on the floor above the origin, rotations
// zero). `estimate`, if set, gets the floor found.
Motion StandOnFloor(const Motion& motion, double fps, FloorEstimate* estimate = nullptr);

// "floor: pitch 14.8 deg, roll -0.3 deg, camera 1496 mm above it (812 contact foot-frames)".
std::string DescribeFloor(const FloorEstimate& floor);

}  // namespace mocapnet
