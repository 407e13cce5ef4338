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
  MOCAPNET_ASSIGN_OR_RETURN(SequenceFilter filter, SequenceFilter::Create(options, fps, model));
  return SequenceMotion(std::move(filter), fps);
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
    const std::array<double, canonical::kChannelCount>* pose = assembler_.LastPose();
    if (floor_ && pose) pose = LiveUpright(*pose);
    if (on_frame) on_frame(timeline[f], source[f] < 0, pose);
  }
}

const std::array<double, canonical::kChannelCount>* SequenceMotion::LiveUpright(
    const std::array<double, canonical::kChannelCount>& pose) {
  if (!first_pose_) first_pose_ = pose;
  if (assembler_.frames() % kLiveFloorFrames == 0) live_floor_ = EstimateFloor(assembler_.Tail(kLiveFloorWindow), fps_);
  if (!live_floor_) return &pose;
  Motion row;
  row.armature = CanonicalArmature();
  row.frames.resize(1, canonical::kChannelCount);
  for (int c = 0; c < canonical::kChannelCount; ++c) row.frames(0, c) = pose[c];
  row = ToUpright(row, *live_floor_, first_pose_->data());
  for (int c = 0; c < canonical::kChannelCount; ++c) live_pose_[c] = row.frames(0, c);
  return &live_pose_;
}

Motion SequenceMotion::Finish(FloorEstimate* floor) const {
  Motion motion = Assemble();
  return floor_ ? StandOnFloor(motion, fps_, floor) : motion;
}

Motion SequenceMotion::Assemble() const {
  if (options().filter != FilterMode::kOffline) return assembler_.Finish();
  std::vector<PoseEstimate> smoothed = unfiltered_;
  SmoothOffline(options(), fps_, smoothed);
  MotionAssembler assembler(1.0 / fps_);
  for (size_t f = 0; f < smoothed.size(); ++f) assembler.AddEstimate(smoothed[f], no_person_[f]);
  return assembler.Finish();
}

}  // namespace mocapnet
