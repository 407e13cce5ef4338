// Refinement: fits the networks' pose to the 2D keypoints it came from
// (inverse kinematics, as MocapNET 2 added after its networks).
//
// Per estimated frame (result kOk), Ceres Solver (Levenberg-Marquardt,
// automatic derivatives) minimizes over the root position and the rotation
// channels its ChannelLimits let vary (the training motion's, and the
// fingers' with WithFingerRanges):
//
//   sum over visible points p of  c_p * rho(|pi(P_p(x)) - k_p|^2)      reprojection
//   + sum over refined channels i of (w_i (x_i - n_i))^2                prior
//   + temporal * sum over refined channels i of (w_i (x_i - q_i))^2     sequences only
//
// with P_p the observable point p (observable_points.h) through a templated
// forward kinematics of the canonical armature (its bone lengths, or the
// performer's: see Proportions below; nothing else of the pose changes), pi the pinhole projection of the caller's
// Camera (camera.h) in pixels, k_p the keypoint in pixels, c_p its
// detector confidence (Keypoints2D::confidence: what the input document
// gave, 1 for points without one; invisible points, among them those below
// the confidence threshold, take no part), rho the Huber or Cauchy loss of scale loss_scale pixels,
// n the network's channels, q the previous refined frame's (angles unwrapped
// to within 180 degrees of n), w_i = prior pixels per degree for rotations
// (kFingerPriorFactor times that for the fingers) and position_prior pixels
// per mm for the root position. Every refined
// rotation channel stays within its limits; a channel whose limits span
// 350 degrees or more (and the root's rotation, which the training
// generator draws freely) is unbounded and wrapped to (-180, 180] after.
// The network's value is clamped into the limits before the solve.
//
// Never worse, never NaN: the refined pose is kept only when the solver
// reports a usable solution whose cost is below the starting cost and every
// channel is finite; otherwise the frame keeps the network's channels
// (RefineStats::refined false).
//
// Sequences: estimate, refine (previous = the last refined estimated frame),
// then the temporal filter (temporal.h); the refinement does not reorder or
// drop frames.
//
// Proportions: a Refiner made with BodyProportions (proportions.h) fits
// through the canonical armature with those segment lengths (the
// performer's), while the channels it writes stay those of the canonical
// armature: the output BVH keeps the canonical offsets. The root placed
// for the performer's body (a bigger body further away) misplaces the
// canonical one in the image, so a second fit follows, the output pass:
// only the root's position and rotation, through the canonical lengths,
// with the same loss, iterations and previous frame and the prior toward the
// first fit's root. The limbs keep the angles fitted through the
// performer's lengths (so MPJPE-PA, which aligns position, rotation and
// scale away, is that of the first fit); the frame keeps the first fit if
// the second does not lower its cost. The proportions are given by the
// user or estimated from a sequence (EstimateProportions).
//
// Fingers: with limits that let them vary (WithFingerRanges), the finger
// channels are refined like the body's, their prior kFingerPriorFactor
// times the body's. A refined joint that no visible point depends on (the
// fingers of a hand without points, the head without face points) is not
// part of the solve: it keeps the network's value, or in a sequence the
// minimum of its two pulls, (n + temporal q) / (1 + temporal), within its
// limits.
//
// Thread safety: RefineOptions, ChannelLimits and the free functions are
// plain values and pure functions; a Refiner is immutable after Create and
// may be shared by threads (each call builds its own Ceres problem);
// a RefineSequenceState belongs to one sequence and one thread at a time.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mocapnet/camera.h"
#include "mocapnet/estimator.h"
#include "mocapnet/keypoints.h"
#include "mocapnet/proportions.h"
#include "mocapnet/status.h"

namespace mocapnet {

enum class RefineLoss { kHuber, kCauchy };

// Defaults chosen on the validation split; see README.md ("Refinement") and
// models/README.md ("Refinement against the 2D keypoints").
struct RefineOptions {
  bool enabled = false;
  int iterations = 5;             // Levenberg-Marquardt iterations at most
  RefineLoss loss = RefineLoss::kHuber;
  double loss_scale = 10;         // pixels: residuals beyond this count less than squared
  double prior = 1.0;             // pixels per degree away from the network's angle
  double position_prior = 0.05;   // pixels per mm away from the network's root position
  double temporal = 1.0;          // weight of the previous-frame term relative to the prior
  bool operator==(const RefineOptions&) const = default;
};

// Field names, as used by SetRefineOption, the messages, the command line
// (--refine, --refine-iterations, ...) and the server's JSON: "refine"
// (on | off), "refine.iterations" (1-100), "refine.loss" (huber | cauchy),
// "refine.loss_scale" (> 0, at most 1000), "refine.prior" and
// "refine.position_prior" (>= 0, at most 1000), "refine.temporal" (>= 0,
// at most 1000).
//
// Checks every field's range; the message names the first bad field, e.g.
// "refine.iterations must be in [1, 100], got 0".
Status ValidateRefineOptions(const RefineOptions& options);
// Sets one field from its text ("on", "5"); refuses an unknown field, a
// malformed number or a value out of range, leaving `options` unchanged.
Status SetRefineOption(std::string_view field, std::string_view value, RefineOptions* options);
// Every field name, in the order above.
const std::vector<std::string_view>& RefineOptionFields();
// One field's current value as SetRefineOption accepts it.
std::string RefineOptionValue(const RefineOptions& options, std::string_view field);
// "refine=on refine.iterations=10 ..." for summaries and session metadata.
std::string DescribeRefineOptions(const RefineOptions& options);

// Per canonical rotation channel, the range the refinement keeps it in
// (degrees): the training motion's range widened by a margin. A channel
// with lower == upper does not vary in training and is not refined.
struct ChannelLimits {
  std::array<double, canonical::kChannelCount> lower{}, upper{};  // position channels unused
  bool Refined(int channel) const { return upper[channel] > lower[channel]; }
};

// The fingers (rThumb1 ... lPinky2: two bones per finger, armature.h). The
// training motion holds every finger at one pose (CMU's capture has no
// fingers; the networks never estimate them), so their channels come out
// fixed from the training ranges. WithFingerRanges opens each finger
// channel that `training` holds fixed to a range around its fixed value,
// so the refinement can bend the fingers to the hand keypoints: in the
// armature's rest pose the palms face down and a finger bends toward the
// palm about its Z axis (positive on the right hand, negative on the left)
// and spreads about Y; X (twist) stays fixed. Per bone, degrees from the
// fixed value, for the right hand (the left's Z range is mirrored):
//   finger base (Index1, Mid1, Ring1, Pinky1): Z -20 .. +90, Y -20 .. +20
//   finger middle (Index2, ...):               Z -10 .. +100
//   thumb base (Thumb1):                       Z -40 .. +40, Y -40 .. +40
//   thumb middle (Thumb2):                     Z -40 .. +40
// Channels `training` already lets vary keep their ranges.
bool IsFingerJoint(int joint);
ChannelLimits WithFingerRanges(const ChannelLimits& training);
// The finger channels' prior is RefineOptions::prior times this: a degree
// of a finger moves its points about a twentieth of what a degree of the
// upper arm moves the hand, so at the body's prior the fingers would hardly
// follow their keypoints (models/README.md, "MocapNET's real sample").
inline constexpr double kFingerPriorFactor = 0.1;

// The file `mocapnet limits` writes (JSON: format "mocapnet-channel-limits",
// version 1, margin_degrees, source, and "channels": one {name, lower,
// upper} per canonical rotation channel, named as Armature::ChannelName).
// Reading refuses a missing or repeated channel, a non-finite bound, lower >
// upper or a bound outside [-360, 360], naming the file and the channel.
Result<ChannelLimits> ReadChannelLimits(const std::string& path);
std::string FormatChannelLimitsJson(const ChannelLimits& limits, double margin_degrees, const std::string& source);

// How one frame went. Reprojection errors are the mean pixel distance over
// the points that took part (0 when none did): initial through the
// refiner's body, final through the canonical armature (what the output
// shows; the same body unless the refiner has proportions).
struct RefineStats {
  bool refined = false;     // the refined pose was kept
  int points = 0;           // visible points that took part
  int iterations = 0;
  double initial_pixels = 0;  // the network's pose (after clamping into the limits)
  double final_pixels = 0;    // what the frame now shows
};

// The last refined frame of a sequence, carried across calls.
struct RefineSequenceState {
  std::optional<std::array<double, canonical::kChannelCount>> previous;
};

// What EstimateProportions found.
struct ProportionFit {
  BodyProportions proportions;  // canonical unless estimated
  bool estimated = false;       // the solver lowered the cost; else the refiner's own proportions were kept
  int frames = 0;               // frames the fit used
  double initial_pixels = 0;    // mean reprojection over them: the networks' poses, the refiner's body
  double final_pixels = 0;      // the jointly fitted poses through the fitted body
};

// The joint fit of EstimateProportions: at most this many frames, spread
// evenly over the sequence; each factor within 1 +- kProportionBound, pulled
// toward 1 by kProportionPrior pixels per unit of factor, per frame used;
// at most kProportionIterations Levenberg-Marquardt iterations.
inline constexpr int kProportionFrames = 48;
inline constexpr double kProportionBound = 0.2;
inline constexpr double kProportionPrior = 20;
inline constexpr int kProportionIterations = 30;

class Refiner {
 public:
  // Refuses invalid options (ValidateRefineOptions), limits with no
  // refined channel and invalid proportions (ValidateBodyProportions).
  // `enabled` is not looked at: callers decide whether to refine.
  static Result<std::shared_ptr<const Refiner>> Create(const RefineOptions& options, const ChannelLimits& limits,
                                                       const BodyProportions& proportions = {});
  // The same options and limits with other proportions.
  Result<std::shared_ptr<const Refiner>> WithProportions(const BodyProportions& proportions) const;

  // The performer's segment factors, from one person's frames and their
  // networks' estimates (same size): the frames estimated kOk with every
  // visible point in front of the camera, at most kProportionFrames of them
  // spread evenly, are fitted together, each frame's root position and
  // rotations (as Refine: the same loss, confidences, priors toward its
  // network's channels and limits, no previous-frame term) and one set of
  // factors shared by all. Sparse Cholesky (the frames couple only through
  // the factors). A 2D view cannot tell a bigger person further
  // off from a smaller one nearer: the priors on the factors and on the root
  // positions settle the overall size. Without a usable frame, or if the
  // solver does not lower the cost, the refiner's own proportions are
  // returned (estimated false). Deterministic.
  ProportionFit EstimateProportions(std::span<const Keypoints2D> points, const Camera& camera,
                                    std::span<const PoseEstimate> estimates) const;

  // Refines one frame in place. Each visible point weighs its confidence
  // (a value outside (0, 1], or NaN, counts as 0). `previous` is null or a
  // canonical row the temporal term pulls toward. Frames whose result is not
  // kOk are left as they are. The camera must be valid (Camera::Validate).
  RefineStats Refine(const Keypoints2D& points, const Camera& camera, const double* previous,
                     PoseEstimate* estimate) const;

  // Independent frames (estimate requests): each frame as Refine with no
  // previous frame; the same result as refining them one by one.
  void RefineFrames(std::span<const Keypoints2D> points, const Camera& camera, std::span<PoseEstimate> estimates,
                    std::span<RefineStats> stats = {}) const;
  // Consecutive frames of one sequence, in order: each estimated frame is
  // pulled toward the previous refined one (state->previous, updated).
  void RefineSequence(std::span<const Keypoints2D> points, const Camera& camera, std::span<PoseEstimate> estimates,
                      RefineSequenceState* state, std::span<RefineStats> stats = {}) const;

  const RefineOptions& options() const { return options_; }
  const ChannelLimits& limits() const { return limits_; }
  const BodyProportions& proportions() const { return proportions_; }

  struct Chains;  // the kinematic chain of every observable point (refine.cpp)
  Refiner(const RefineOptions& options, const ChannelLimits& limits, const BodyProportions& proportions);
  ~Refiner();

 private:
  RefineOptions options_;
  ChannelLimits limits_;
  BodyProportions proportions_;
  Armature body_;  // the canonical armature with proportions_ (ScaledArmature)
  std::unique_ptr<const Chains> chains_;
};

// Mean pixel distance between the projections of a canonical row's
// observable points and the visible keypoints (0 if none is visible, or a
// visible point is not in front of the camera), through the canonical
// armature or `body` (an armature of the canonical hierarchy).
double ReprojectionPixels(const double* channels, const Keypoints2D& points, const Camera& camera);
double ReprojectionPixels(const double* channels, const Keypoints2D& points, const Camera& camera,
                          const Armature& body);

}  // namespace mocapnet
