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
// Thread safety: pure function.
#pragma once

#include <string>
#include <vector>

#include "mocapnet/estimator.h"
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
};

Result<SequenceReport> RunSequenceEvaluation(const Estimator& estimator, const std::vector<std::string>& files,
                                             const SequenceEvaluationOptions& options);

std::string FormatSequenceMarkdown(const SequenceReport& report);
std::string FormatSequenceJson(const SequenceReport& report);

}  // namespace mocapnet
