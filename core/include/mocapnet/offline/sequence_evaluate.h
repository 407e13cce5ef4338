// Sequence evaluation behind `mocapnet eval --sequence`: how the temporal
// filters (mocapnet/temporal.h) change accuracy, jitter, front/back flips
// and lag on whole clips seen as a video.
//
// Per BVH file (canonical armature), its every stride-th frame in order at
// the clip's true frame rate (PoseLibrary::clip_pose_interval: 30 fps at
// stride 4 for every CMU file) is one video seen by one fixed camera placed
// as the training generator places a pose (seeded): a random heading about
// the vertical axis, the clip's mean root position at a random image point
// and depth in [depth_min_mm, depth_max_mm]; the clip's own root motion and
// rotation are kept. Of 20 such placements the first that keeps every frame
// in the image is used, else the one that keeps the most; frames that leave
// the image have no person. Self-occlusion is on, the poses are not
// perturbed. Per noise level, every frame gets Gaussian pixel noise of sigma
// (per 1920 px), each visible point except neck and midhip is dropped with
// joint_drop_probability, and a whole frame with frame_drop_probability (no
// person: the detector missed it). The same noisy frames feed every setting:
//
//   "per frame"   the estimator alone (class by heading per frame), missing
//                 frames held;
//   "hysteresis"  classes by SequenceFilter::ChooseClasses, filter off;
//   "causal"      hysteresis + the One Euro filter (SequenceFilter::Filter);
//   "offline"     hysteresis + SmoothOffline.
// With a refiner (refine.h), three more: the "hysteresis" estimates refined
// in order (Refiner::RefineSequence, the camera of the placement), then
// "refine" (no filter), "refine + causal" and "refine + offline".
//
// Scores, over the frames from each clip's first estimate on:
//   * MPJPE-PA (mm) over EvalJoints(), as RunEvaluation;
//   * jitter: the mean over frames and joints of |p(t+1) - 2 p(t) + p(t-1)|,
//     p the eval joints relative to the hip (mm / frame^2), for the output
//     and for the ground truth;
//   * root error: the mean distance of the hip from the truth's (mm), and
//     root jitter: the mean |second difference| of the hip position;
//   * flips: frames whose class side differs from the previous frame's while
//     the truth's side (SectorOf the true heading) does not; and the share of
//     frames whose class side is the truth's;
//   * lag (frames): the shift L in [-10, 10] that minimises the mean squared
//     difference between the setting's hip-relative joints at t and the
//     "hysteresis" output's at t - L (parabolic sub-frame refinement); the
//     filters' added latency.
//
// Floor (floor.h). With a camera mount, each clip is instead placed on the
// floor (its own Y, the CMU floor at Y = 0) in front of a camera at that
// height, pitch and roll above the world origin: a random heading, the
// clip's mean root under a random image point at a random depth; the
// camera sees it through ToCameraFrame. With `floor` set as well, the last
// setting ("refine + offline" with a refiner, else "offline") is assembled
// as `mocapnet convert` does (MotionAssembler) and, with floor on, put
// upright with its feet locked (StandOnFloor; off: the camera frame as
// written), then scored against the upright truth per noise level:
//   * the lower ankle's height: median and spread (standard deviation)
//     over frames, output and truth (the output's floor is Y = 0 of its
//     frame: with floor off, the camera's);
//   * lean: the mean angle between hip-to-neck and +Y, output and truth;
//   * contact: over the truth's contact frames (DetectContacts on the
//     truth), the mean |ankle height - truth's| and the mean horizontal
//     ankle movement per frame (sliding, mm / frame), output and truth;
//   * the recovered floor: the angle between its normal and the true up
//     (off: the camera's own Y, i.e. the camera's tilt), and its height
//     error.
//
// Thread safety: pure function.
#pragma once

#include <string>
#include <vector>

#include <optional>

#include "mocapnet/estimator.h"
#include "mocapnet/floor.h"
#include "mocapnet/offline/dataset.h"
#include "mocapnet/refine.h"
#include "mocapnet/temporal.h"

namespace mocapnet {

struct SequenceEvaluationOptions {
  std::vector<double> noise_pixels = {0, 5, 10};
  int stride = 4;
  std::uint64_t seed = 1;
  int limit_frames = 0;  // per clip, the first this many; 0 = all
  double joint_drop_probability = 0.05;
  double frame_drop_probability = 0.02;
  TemporalOptions temporal;  // hysteresis and filter parameters; the mode comes from each setting
  GeneratorOptions generator;  // camera, depth range, occlusion
  const Refiner* refiner = nullptr;  // null: no refined settings
  PointMask layout = LayoutPoints(KeypointFormat::kInternal, false);  // as EvaluationOptions::layout
  std::optional<CameraMount> mount;  // the camera above a floor (see above); nullopt: the generator's placement
  std::optional<bool> floor;         // with a mount: score the floor with it on or off
};

struct FloorScores {
  std::string setting;  // "offline" or "refine + offline", then " + floor on|off"
  double noise = 0;
  int frames = 0;
  double ankle_median = 0, truth_ankle_median = 0;  // mm, the lower ankle's height
  double ankle_spread = 0, truth_ankle_spread = 0;  // mm, its standard deviation
  double lean = 0, truth_lean = 0;                  // degrees, mean
  int contact_frames = 0;                           // foot-frames of truth contact
  double contact_height_error = 0;                  // mm, mean
  double sliding = 0, truth_sliding = 0;            // mm / frame during contact
  double floor_tilt = 0;                            // degrees from the true up
  double floor_height_error = 0;                    // mm, mean |estimated - true camera height|
};

struct SequenceScores {
  std::string setting;
  double noise = 0;
  int frames = 0;         // frames scored
  int not_estimated = 0;  // of those, frames without an estimate (held or interpolated)
  double mpjpe_pa = 0;
  double jitter = 0, truth_jitter = 0;  // mm / frame^2
  double root_error = 0;                // mm
  double root_jitter = 0;               // mm / frame^2
  int flips = 0;
  double class_right = 0;  // share of frames
  double lag_frames = 0;
};

struct SequenceReport {
  std::vector<std::string> clips;  // "name: N frames at F fps"
  std::string temporal;            // DescribeTemporalOptions of the filter settings
  std::vector<SequenceScores> rows;  // per setting and noise level, over all clips
  std::string mount;                 // "pitch 15 deg, roll 0 deg, height 1500 mm", or empty
  std::vector<FloorScores> floor;    // per noise level, with options.floor
};

Result<SequenceReport> RunSequenceEvaluation(const Estimator& estimator, const std::vector<std::string>& files,
                                             const SequenceEvaluationOptions& options);

std::string FormatSequenceMarkdown(const SequenceReport& report);
std::string FormatSequenceJson(const SequenceReport& report);

}  // namespace mocapnet
