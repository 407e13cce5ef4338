// MotionAssembler: per-frame estimates -> a complete BVH motion.
//
// The output starts with a T-pose frame (all rotations zero, at the first
// estimated root position): importers such as Blender take it as the rest
// pose cue (paper section 3). Then one row per input frame, in order:
//   * an estimated frame gives its channels;
//   * a frame a temporal filter filled in (kFilled, temporal.h: held or
//     interpolated) gives its channels but counts as missing;
//   * a frame with no person, or too few visible joints, repeats the last
//     estimated pose (frames before the first estimate take the first
//     estimate), so the motion never jumps to a default pose;
//   * if no frame at all could be estimated, every row is the estimator's
//     fallback (rest pose 3 m ahead) and estimated() is 0.
// No input frame is dropped: rows() == 1 + frames added.
//
// Thread safety: one thread at a time.
#pragma once

#include <vector>

#include "mocapnet/bvh.h"
#include "mocapnet/estimator.h"

namespace mocapnet {

class MotionAssembler {
 public:
  explicit MotionAssembler(double frame_time) : frame_time_(frame_time) {}

  // A frame's estimate; a frame without one (result not kOk) counts as
  // having no person if no_person, else as having too few joints.
  void AddEstimate(const PoseEstimate& estimate, bool no_person = false);
  void AddMissing(bool no_person);  // no person, or the detector saw too little

  int frames() const { return static_cast<int>(kinds_.size()); }
  int estimated() const { return estimated_; }
  int no_person() const { return no_person_; }
  int too_few_points() const { return too_few_; }

  // The pose the last added frame shows (what Finish() writes for it), or
  // nullptr while no frame has been estimated yet (Finish() then gives those
  // frames the first estimate, which a live caller does not know yet).
  const std::array<double, canonical::kChannelCount>* LastPose() const {
    return kinds_.empty() || kinds_.back() < 0 ? nullptr : &rows_[kinds_.back()];
  }

  // The whole motion on the canonical armature (frames() + 1 rows).
  Motion Finish() const;
  // The last min(rows, frames()) frames as Finish() shows them, without the
  // T-pose row (the live floor estimate's window, floor.h).
  Motion Tail(int rows) const;

 private:
  double frame_time_;
  std::vector<std::array<double, canonical::kChannelCount>> rows_;  // estimated and filled rows
  std::vector<int> kinds_;  // per frame: index into rows_ of the pose it shows, or -1 before the first
  int estimated_ = 0, no_person_ = 0, too_few_ = 0;
};

}  // namespace mocapnet
