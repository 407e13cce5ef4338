// SequenceMotion: the estimates of a sequence, in order, to its complete
// BVH motion, with the temporal settings of mocapnet/temporal.h.
//
// The one implementation of "a sequence" that `mocapnet convert`, streaming
// sessions and the server's one-shot conversion share, so the same frames
// with the same settings give the same file wherever they are converted:
//
//   motion.ChooseClasses(headings, classes)      // hysteresis (class A output)
//   ... estimate the frames with those classes ...
//   motion.Append(estimates, source)             // causal filter, hold, assemble
//   motion.Finish()                              // the BVH motion
//
// any number of frames at a time, in order. With FilterMode::kOffline the
// unfiltered estimates are kept, and Finish() smooths the whole sequence
// (SmoothOffline); the poses Append reports are then the unsmoothed ones
// (held over missing frames), since later frames are not known yet.
//
// Floor (SetFloor(true), floor.h): Finish() gives the motion upright with
// the floor at Y = 0 and the planted feet locked (StandOnFloor over the
// whole sequence). The live path cannot see the future: from the
// kLiveFloorFrames-th frame on, the poses Append reports are put upright
// with the floor estimated from the latest kLiveFloorWindow frames so far
// (re-estimated every kLiveFloorFrames frames, so a live pose can shift a
// little at each update), without foot locking; before that they stay in
// the camera frame. Single frames are never put upright.
//
// Thread safety: one thread at a time.
#pragma once

#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "mocapnet/floor.h"
#include "mocapnet/sequence.h"
#include "mocapnet/temporal.h"

namespace mocapnet {

inline constexpr int kLiveFloorFrames = 30;
inline constexpr int kLiveFloorWindow = 900;

class SequenceMotion {
 public:
  // Validates the options and fps (> 0); the model must outlive the motion.
  static Result<SequenceMotion> Create(const TemporalOptions& options, double fps, const PoseModel& model);

  void ChooseClasses(std::span<const Estimator::Heading> headings, std::span<int> classes) {
    filter_.ChooseClasses(headings, classes);
  }

  // Called for each appended frame: its filtered estimate, whether it had no
  // person, and the pose the motion shows for it (nullptr before the first
  // estimated frame).
  using FrameCallback =
      std::function<void(const PoseEstimate& frame, bool no_person, const std::array<double, canonical::kChannelCount>* pose)>;

  // Appends source.size() frames: source[f] indexes `estimates` (the frames
  // with a person, as estimated with the chosen classes) or is -1 (no person).
  void Append(std::span<const PoseEstimate> estimates, std::span<const int> source, const FrameCallback& on_frame = {});

  int frames() const { return assembler_.frames(); }
  const MotionAssembler& assembler() const { return assembler_; }
  const TemporalOptions& options() const { return filter_.options(); }

  // Off by default. The live path follows it from the next Append on;
  // Finish() whenever it is called.
  void SetFloor(bool on) { floor_ = on; }
  bool floor() const { return floor_; }
  // The floor the live path uses now (empty before the first estimate).
  const std::optional<FloorEstimate>& live_floor() const { return live_floor_; }

  // With the floor on, `floor`, if set, gets the whole sequence's floor.
  Motion Finish(FloorEstimate* floor = nullptr) const;

 private:
  SequenceMotion(SequenceFilter filter, double fps);
  Motion Assemble() const;  // the camera-frame motion
  // The live pose upright (floor on), or `pose` itself before the first floor estimate.
  const std::array<double, canonical::kChannelCount>* LiveUpright(const std::array<double, canonical::kChannelCount>& pose);

  SequenceFilter filter_;
  double fps_;
  MotionAssembler assembler_;
  std::vector<PoseEstimate> unfiltered_;  // kOffline only: every frame, for Finish()
  std::vector<bool> no_person_;           // kOffline only
  bool floor_ = false;
  std::optional<FloorEstimate> live_floor_;
  std::optional<std::array<double, canonical::kChannelCount>> first_pose_;  // the live origin
  std::array<double, canonical::kChannelCount> live_pose_{};
};

}  // namespace mocapnet
