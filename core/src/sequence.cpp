#include "mocapnet/sequence.h"

#include <algorithm>

namespace mocapnet {

void MotionAssembler::AddEstimate(const PoseEstimate& estimate, bool no_person) {
  if (estimate.result == FrameResult::kTooFewPoints) {
    AddMissing(no_person);
    return;
  }
  rows_.push_back(estimate.channels);
  kinds_.push_back(static_cast<int>(rows_.size()) - 1);
  if (estimate.result == FrameResult::kOk) {
    ++estimated_;
  } else {
    ++(no_person ? no_person_ : too_few_);
  }
}

void MotionAssembler::AddMissing(bool no_person) {
  kinds_.push_back(static_cast<int>(rows_.size()) - 1);
  ++(no_person ? no_person_ : too_few_);
}

Motion MotionAssembler::Finish() const {
  Motion m;
  m.armature = CanonicalArmature();
  m.frame_time = frame_time_;
  m.frames.resize(frames() + 1, canonical::kChannelCount);
  const std::array<double, canonical::kChannelCount> fallback = Estimator::FallbackChannels();
  const std::array<double, canonical::kChannelCount>& first = rows_.empty() ? fallback : rows_.front();
  m.frames.row(0).setZero();
  for (int c = 0; c < 3; ++c) m.frames(0, c) = first[c];  // hip position channels
  for (int f = 0; f < frames(); ++f) {
    const int k = kinds_[f];
    const std::array<double, canonical::kChannelCount>& row = k >= 0 ? rows_[k] : first;
    for (int c = 0; c < canonical::kChannelCount; ++c) m.frames(f + 1, c) = row[c];
  }
  return m;
}

Motion MotionAssembler::Tail(int rows) const {
  Motion m;
  m.armature = CanonicalArmature();
  m.frame_time = frame_time_;
  const int n = std::max(0, std::min(rows, frames()));
  m.frames.resize(n, canonical::kChannelCount);
  if (rows_.empty()) {
    m.frames.resize(0, canonical::kChannelCount);
    return m;
  }
  for (int r = 0; r < n; ++r) {
    const int k = kinds_[frames() - n + r];
    const std::array<double, canonical::kChannelCount>& row = rows_[k >= 0 ? k : 0];
    for (int c = 0; c < canonical::kChannelCount; ++c) m.frames(r, c) = row[c];
  }
  return m;
}

}  // namespace mocapnet
