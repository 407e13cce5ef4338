// Estimator: 2D keypoints -> one canonical BVH motion row per frame.
//
// The pipeline per frame: internal keypoints -> network input (NSDM + raw,
// nsdm.h) -> orientation encoder (heading ry) -> the class whose heading
// sector holds ry (PoseModel::ClassOfHeading), or the class the caller
// forces -> its angle and root-position encoders -> 132 channels.
// Frames are batched: each network runs once over all frames routed to it,
// and the batch and single-frame paths give identical results, forced or
// not. Forcing a frame to the class it would have chosen gives the same
// result, bit for bit, as not forcing it. Sequence users force classes to
// keep a side-on person from flipping between classes (temporal.h).
//
// A frame is estimated only when its torso is measurable (neck and midhip
// visible) and at least kMinVisibleBodyPoints of the 25 body points are
// visible; otherwise its result is kTooFewPoints and its channels are the
// rest pose at the camera's centre line (finite, never NaN): sequence users
// (convert, streaming sessions) hold the previous pose instead.
//
// Thread safety: an Estimator is immutable and may be shared; each thread
// passes its own Workspace (buffers grow to the largest batch, then calls
// allocate nothing).
#pragma once

#include <array>
#include <memory>
#include <span>
#include <vector>

#include "mocapnet/keypoints.h"
#include "mocapnet/pose_model.h"

namespace mocapnet {

inline constexpr int kMinVisibleBodyPoints = 8;

enum class FrameResult {
  kOk,            // estimated
  kTooFewPoints,  // not estimable; channels are FallbackChannels()
  kFilled,        // not estimated; channels filled in from its neighbours by a temporal filter (temporal.h)
};

struct PoseEstimate {
  FrameResult result = FrameResult::kTooFewPoints;
  int class_index = -1;       // the pose class used
  float heading_degrees = 0;  // the orientation encoder's ry
  std::array<double, canonical::kChannelCount> channels{};
};

class Estimator {
 public:
  class Workspace;

  explicit Estimator(std::shared_ptr<const PoseModel> model);

  // Estimates frames.size() frames into out (same size). `classes` is
  // empty (every frame chooses its class by heading) or holds one entry per
  // frame: -1 to choose by heading, else the index of the class to use
  // (< model().classes().size(); anything else is a caller bug and aborts).
  void Estimate(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out, Workspace* ws,
                std::span<const int> classes = {}) const;
  PoseEstimate EstimateOne(const Keypoints2D& frame, Workspace* ws) const;

  // Runs only the orientation encoder (class A: one encoder against a
  // class's 54; 1/39 of the weights a frame uses at lambda 1.0, 1/16 at
  // 2.0): out (same size as frames) gets per frame the result (kOk or
  // kTooFewPoints) and the heading that Estimate would report, bit for bit.
  struct Heading {
    FrameResult result = FrameResult::kTooFewPoints;
    float degrees = 0;
  };
  void EstimateHeadings(std::span<const Keypoints2D> frames, std::span<Heading> out, Workspace* ws) const;

  const PoseModel& model() const { return *model_; }

  // The result for a frame that cannot be estimated (rest pose, 3 m ahead).
  static std::array<double, canonical::kChannelCount> FallbackChannels();
  // Whether a frame has enough visible points to be estimated.
  static bool Estimable(const Keypoints2D& frame);

 private:
  // Network inputs and headings of the estimable frames; returns how many.
  int RunOrientation(std::span<const Keypoints2D> frames, Workspace* ws) const;

  std::shared_ptr<const PoseModel> model_;
};

class Estimator::Workspace {
 public:
  Workspace() = default;

 private:
  friend class Estimator;
  std::vector<float> raw, scaled, raw_part, out_angles, out_position, out_heading;
  std::vector<int> routed, class_of;  // per frame: row among the estimable frames (-1: none), class
  std::vector<float> heading;         // per frame: degrees
  MlpBank::Workspace bank;
};

}  // namespace mocapnet
