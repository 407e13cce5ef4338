// Accuracy measures: MPJPE after Procrustes (similarity) alignment and
// root-aligned MPJPE, over a documented set of body joints.
//
// Thread safety: pure functions.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include "mocapnet/offline/random.h"
#include <string>
#include <vector>

#include "mocapnet/estimator.h"
#include "mocapnet/kinematics.h"
#include "mocapnet/offline/dataset.h"
#include "mocapnet/refine.h"

namespace mocapnet {

// The 15 canonical joints errors are measured on: hip, neck, head, r/l
// shoulder (rShldr, lShldr), elbow (rForeArm, lForeArm), wrist (rHand,
// lHand), hip joint (rThigh, lThigh), knee (rShin, lShin) and ankle (rFoot,
// lFoot).
inline constexpr int kEvalJointCount = 15;
const std::array<int, kEvalJointCount>& EvalJoints();
const char* EvalJointName(int k);

// 3 x kEvalJointCount positions (mm) of the evaluation joints of a canonical pose.
Eigen::Matrix<double, 3, kEvalJointCount> EvalJointPositions(const JointTransforms& canonical_pose);
// The same for a canonical motion row (forward kinematics of the canonical armature).
Eigen::Matrix<double, 3, kEvalJointCount> EvalJointPositions(const double* canonical_row);

// Detector-like pixel noise: Gaussian, sigma pixels per 1920 pixels of frame
// width, on every visible point.
Keypoints2D AddPixelNoise(const Keypoints2D& points, double sigma_pixels, const Camera& camera, offline::Random* rng);

struct JointErrors {
  double mean = 0;                                 // mm
  Eigen::Matrix<double, 1, kEvalJointCount> per_joint;  // mm
};

// Mean per-joint distance after the similarity transform (scale, rotation,
// translation) that best maps `predicted` onto `truth` (Umeyama's method).
JointErrors ProcrustesError(const Eigen::Matrix<double, 3, kEvalJointCount>& predicted,
                            const Eigen::Matrix<double, 3, kEvalJointCount>& truth);
// Mean per-joint distance after translating `predicted` so the hips coincide.
JointErrors RootAlignedError(const Eigen::Matrix<double, 3, kEvalJointCount>& predicted,
                             const Eigen::Matrix<double, 3, kEvalJointCount>& truth);

// ---------------------------------------------------------------------------
// The evaluation harness behind `mocapnet eval`.
//
// For every BVH file (canonical armature): take every stride-th frame, place
// it with a random camera exactly as the training generator does (seeded,
// class A's full orientation range, perturbation and self-occlusion on,
// clean projections), then for each noise level add Gaussian pixel noise of
// sigma pixels (per 1920 pixels of frame width) to the visible points and
// estimate. The same placements are used at every noise level and for every
// method, so rows differ only by noise and method. Errors are measured with
// forward kinematics of the canonical armature on the prediction and on the
// ground truth, over EvalJoints().
//
// Methods: "mocapnet" (the estimator), and as baselines "mean pose" (the
// mean training pose: what knowing nothing scores) and "nearest neighbour"
// (the pose of the training render whose NSDM is closest to the query's);
// optionally "oracle", the ground truth itself, which checks the scoring path,
// and "mocapnet + refine", the estimator's poses refined (refine.h, each
// frame on its own, with the placement's camera, through the refiner's
// proportions), with "mocapnet + refine, proportions auto" (through the
// proportions Refiner::EstimateProportions finds from the file's frames at
// that noise level) and "mocapnet + refine, proportions true" (through the
// proportions the file was rendered with).
//
// Bodies: the frames are rendered through generator.body (proportions.h;
// canonical by default), or with render_proportion_spread > 0 through a body
// drawn per file (each factor uniform in 1 +- spread, from the seed and the
// file's index). The truth stays the canonical armature's joints under the
// true channels: the output is on the canonical armature.

struct EvaluationOptions {
  std::vector<double> noise_pixels = {0};
  int stride = 8;
  std::uint64_t seed = 1;
  int limit_frames = 0;           // per file; 0 = all
  int baseline_renders = 20000;   // nearest-neighbour database size
  bool oracle = false;            // add an "oracle" row: the ground truth scored by the same code (0 mm)
  GeneratorOptions generator;     // camera, occlusion; noise and dropping are set by the harness
  const Refiner* refiner = nullptr;  // null: no "mocapnet + refine" rows
  bool proportions_auto = false;     // with a refiner: the "proportions auto" rows
  bool proportions_true = false;     // with a refiner: the "proportions true" rows
  double render_proportion_spread = 0;
  // The points a detector layout gives (keypoints.h, LayoutPoints); the
  // others are hidden in every query before estimation. Default: all 57.
  PointMask layout = LayoutPoints(KeypointFormat::kInternal, false);
};

struct MethodScores {
  std::string method;
  double noise = 0;
  int frames = 0;          // frames scored
  int failed = 0;          // frames the method could not estimate (too few points)
  double mpjpe_pa = 0;     // mm
  double mpjpe_root = 0;   // mm, root-aligned, no Procrustes
  Eigen::Matrix<double, 1, kEvalJointCount> per_joint_pa = Eigen::Matrix<double, 1, kEvalJointCount>::Zero();
  int class_correct = -1;  // frames whose class A pick matched the truth (-1: not applicable)
};

struct FileScores {
  std::string file;
  std::vector<MethodScores> rows;
  BodyProportions rendered;                  // the body its frames were rendered with
  std::vector<BodyProportions> estimated;    // per noise level, with proportions_auto
};

struct EvaluationReport {
  std::vector<FileScores> files;
  std::vector<MethodScores> overall;  // per method and noise level, over all files
  std::vector<double> noise_pixels;   // the noise levels, in order
  double estimator_frames_per_second = 0;
  double refine_milliseconds_per_frame = 0;  // 0 without a refiner
  int classes = 2;
};

// `baseline_train` may be null: no baselines then.
Result<EvaluationReport> RunEvaluation(const Estimator& estimator, const std::vector<std::string>& files,
                                       const PoseLibrary* baseline_train, const EvaluationOptions& options);

std::string FormatEvaluationMarkdown(const EvaluationReport& report);
std::string FormatEvaluationJson(const EvaluationReport& report);

}  // namespace mocapnet
