#include "mocapnet/sequence_motion.h"

namespace mocapnet {

namespace {

// What a frame without a person contributes before filtering.
PoseEstimate Nobody() {
  PoseEstimate nobody;
  nobody.channels = Estimator::FallbackChannels();
  return nobody;
}

}  // namespace

Result<SequenceMotion> SequenceMotion::Create(const TemporalOptions& options, double fps, const PoseModel& model) {
  Result<SequenceFilter> filter = SequenceFilter::Create(options, fps, model);
  if (!filter.ok()) return filter.status();
  return SequenceMotion(std::move(*filter), fps);
}

SequenceMotion::SequenceMotion(SequenceFilter filter, double fps)
    : filter_(std::move(filter)), fps_(fps), assembler_(1.0 / fps) {}

void SequenceMotion::Append(std::span<const PoseEstimate> estimates, std::span<const int> source,
                            const FrameCallback& on_frame) {
  const PoseEstimate nobody = Nobody();
  std::vector<PoseEstimate> timeline;
  timeline.reserve(source.size());
  for (int s : source) timeline.push_back(s < 0 ? nobody : estimates[s]);
  if (options().filter == FilterMode::kOffline) {
    unfiltered_.insert(unfiltered_.end(), timeline.begin(), timeline.end());
    for (int s : source) no_person_.push_back(s < 0);
  }
  filter_.Filter(timeline);
  for (size_t f = 0; f < timeline.size(); ++f) {
    assembler_.AddEstimate(timeline[f], source[f] < 0);
    if (on_frame) on_frame(timeline[f], source[f] < 0, assembler_.LastPose());
  }
}

Motion SequenceMotion::Finish() const {
  if (options().filter != FilterMode::kOffline) return assembler_.Finish();
  std::vector<PoseEstimate> smoothed = unfiltered_;
  SmoothOffline(options(), fps_, smoothed);
  MotionAssembler assembler(1.0 / fps_);
  for (size_t f = 0; f < smoothed.size(); ++f) assembler.AddEstimate(smoothed[f], no_person_[f]);
  return assembler.Finish();
}

}  // namespace mocapnet
