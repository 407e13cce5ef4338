#include "mocapnet/estimator.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "mocapnet/nsdm.h"

namespace mocapnet {

namespace {

constexpr double kDegrees = 180.0 / M_PI;

void Grow(std::vector<float>* v, size_t n) {
  if (v->size() < n) v->resize(n);
}

// The estimator's MlpBank::Forward calls cannot fail: PoseModel::Load checked
// every bank's shape against the sizes used here (nsdm::kInputSize,
// keypoints::kInputSize, the channels), and the buffers are grown to them
// first. A failure is a bug, so it stops the process naming the call.
void CheckForward(const Status& status, const char* bank) {
  if (status.ok()) return;
  std::fprintf(stderr, "Estimator: the %s bank's Forward failed: %s\n", bank, status.ToString().c_str());
  std::abort();
}

}  // namespace

Estimator::Estimator(std::shared_ptr<const PoseModel> model) : model_(std::move(model)) {}

bool Estimator::Estimable(const Keypoints2D& frame) {
  int body = 0;
  for (int p = 0; p < keypoints::kBodyPoints; ++p) body += frame.visible(p);
  if (body < kMinVisibleBodyPoints || !frame.visible(keypoints::kNeck) || !frame.visible(keypoints::kMidHip)) {
    return false;
  }
  std::array<float, nsdm::kFeatureSize> scratch;
  return ComputeNsdm(frame, scratch.data());
}

std::array<double, canonical::kChannelCount> Estimator::FallbackChannels() {
  std::array<double, canonical::kChannelCount> c{};
  c[2] = 3000.0;  // hip Zposition: 3 m in front of the camera
  return c;
}

PoseEstimate Estimator::EstimateOne(const Keypoints2D& frame, Workspace* ws) const {
  PoseEstimate out;
  Estimate(std::span<const Keypoints2D>(&frame, 1), std::span<PoseEstimate>(&out, 1), ws);
  return out;
}

int Estimator::RunOrientation(std::span<const Keypoints2D> frames, Workspace* ws) const {
  const int n = static_cast<int>(frames.size());
  const int d = nsdm::kInputSize;
  Grow(&ws->raw, static_cast<size_t>(n) * d);
  Grow(&ws->scaled, static_cast<size_t>(n) * d);
  ws->routed.assign(n, -1);
  ws->heading.assign(n, 0.0f);
  int usable = 0;
  for (int i = 0; i < n; ++i) {
    if (!Estimable(frames[i])) continue;
    BuildNetworkInput(frames[i], ws->raw.data() + static_cast<size_t>(i) * d);
    model_->orientation().scaler.Apply(ws->raw.data() + static_cast<size_t>(i) * d,
                                        ws->scaled.data() + static_cast<size_t>(usable) * d);
    ws->routed[i] = usable++;
  }
  if (usable == 0) return 0;
  Grow(&ws->out_heading, 2 * static_cast<size_t>(usable));
  CheckForward(model_->orientation().heading.Forward({ws->scaled.data(), d, usable}, {ws->out_heading.data(), 2, usable},
                                                    &ws->bank),
               "orientation");
  for (int i = 0; i < n; ++i) {
    const int row = ws->routed[i];
    if (row < 0) continue;
    ws->heading[i] = static_cast<float>(std::atan2(ws->out_heading[2 * row], ws->out_heading[2 * row + 1]) * kDegrees);
  }
  return usable;
}

void Estimator::EstimateHeadings(std::span<const Keypoints2D> frames, std::span<Heading> out, Workspace* ws) const {
  RunOrientation(frames, ws);
  for (size_t i = 0; i < frames.size(); ++i) {
    const bool estimable = ws->routed[i] >= 0;
    out[i] = Heading{estimable ? FrameResult::kOk : FrameResult::kTooFewPoints, ws->heading[i]};
  }
}

void Estimator::Estimate(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out, Workspace* ws,
                         std::span<const int> classes) const {
  const int n = static_cast<int>(frames.size());
  const int d = nsdm::kInputSize;
  const int class_count = static_cast<int>(model_->classes().size());
  if (!classes.empty() && classes.size() != frames.size()) {
    std::fprintf(stderr, "Estimator::Estimate: %zu forced classes for %d frames\n", classes.size(), n);
    std::abort();
  }
  for (int forced : classes) {
    if (forced < -1 || forced >= class_count) {
      std::fprintf(stderr, "Estimator::Estimate: forced class %d, the model has %d\n", forced, class_count);
      std::abort();
    }
  }
  for (int i = 0; i < n; ++i) {
    out[i] = PoseEstimate{};
    out[i].channels = FallbackChannels();
  }
  if (RunOrientation(frames, ws) == 0) return;
  std::vector<int>& order = ws->routed;
  std::vector<int>& class_of = ws->class_of;
  class_of.assign(n, -1);
  for (int i = 0; i < n; ++i) {
    if (order[i] < 0) continue;
    out[i].heading_degrees = ws->heading[i];
    const bool forced = !classes.empty() && classes[i] >= 0;
    class_of[i] = forced ? classes[i] : model_->ClassOfHeading(out[i].heading_degrees);
  }

  for (size_t k = 0; k < model_->classes().size(); ++k) {
    const PoseClass& pc = model_->classes()[k];
    // Gather this class's frames, scaled by its own standardization.
    int m = 0;
    for (int i = 0; i < n; ++i) {
      if (class_of[i] != static_cast<int>(k)) continue;
      pc.scaler.Apply(ws->raw.data() + static_cast<size_t>(i) * d, ws->scaled.data() + static_cast<size_t>(m) * d);
      order[i] = m++;
    }
    if (m == 0) continue;
    const int e = pc.angles.shape().num_encoders;
    Grow(&ws->out_angles, static_cast<size_t>(m) * 2 * e);
    Grow(&ws->raw_part, static_cast<size_t>(m) * keypoints::kInputSize);
    Grow(&ws->out_position, static_cast<size_t>(m) * 3);
    for (int j = 0; j < m; ++j) {
      std::copy_n(ws->scaled.data() + static_cast<size_t>(j) * d + nsdm::kFeatureSize, keypoints::kInputSize,
                  ws->raw_part.data() + static_cast<size_t>(j) * keypoints::kInputSize);
    }
    CheckForward(pc.angles.Forward({ws->scaled.data(), d, m}, {ws->out_angles.data(), 2 * e, m}, &ws->bank), "angles");
    CheckForward(pc.position.Forward({ws->raw_part.data(), keypoints::kInputSize, m}, {ws->out_position.data(), 3, m},
                                     &ws->bank),
                 "position");
    for (int i = 0; i < n; ++i) {
      if (class_of[i] != static_cast<int>(k)) continue;
      const int j = order[i];
      PoseEstimate& r = out[i];
      r.result = FrameResult::kOk;
      r.class_index = static_cast<int>(k);
      for (int c = 0; c < canonical::kChannelCount; ++c) r.channels[c] = pc.constants[c];
      const float* a = ws->out_angles.data() + static_cast<size_t>(j) * 2 * e;
      for (int q = 0; q < e; ++q) r.channels[pc.angle_channels[q]] = std::atan2(a[2 * q], a[2 * q + 1]) * kDegrees;
      float target[3];
      for (int q = 0; q < 3; ++q) target[q] = ws->out_position[3 * j + q] * pc.position_std[q] + pc.position_mean[q];
      DecodeRootTarget(target, frames[i].u(keypoints::kMidHip), frames[i].v(keypoints::kMidHip), r.channels.data());
      for (double& v : r.channels) {
        if (!std::isfinite(v)) v = 0.0;  // cannot happen with finite weights; never let NaN out
      }
    }
  }
}

}  // namespace mocapnet
