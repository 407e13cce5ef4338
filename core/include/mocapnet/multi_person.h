// Several people in one sequence: detector frames -> tracks (tracking.h) ->
// one complete motion per person, and the single-person sequence that
// follows the main performer.
//
//   tracked = TrackSequence(frames, camera, threshold, tracker_options, where)
//   MainPersonFrames(tracked)          // one entry per frame: the default output
//   TrackFrames(tracked, id)           // the frames of one track, first to last
//   EstimateSequences(estimator, temporal, fps, {frames...}, progress, refinement)
//
// EstimateSequences runs the estimator over every person's frames together
// (shared batches: one forward pass per network for all people of up to
// kSequenceBatch frames), while each person keeps its own SequenceMotion
// (hysteresis, filter, hold), so a person's motion is the same as if its
// frames were converted alone. With a refiner (refine.h), each person's
// estimates are refined in order (Refiner::RefineSequence, one state per
// person) before the filter.
//
// Thread safety: pure functions.
#pragma once

#include <functional>
#include <span>
#include <string>
#include <vector>

#include "mocapnet/estimator.h"
#include "mocapnet/keypoint_io.h"
#include "mocapnet/refine.h"
#include "mocapnet/sequence_motion.h"
#include "mocapnet/tracking.h"

namespace mocapnet {

inline constexpr int kSequenceBatch = 256;

struct TrackedSequence {
  std::vector<int> frame_numbers;                // per frame, as read (file names, CSV frameNumber)
  std::vector<std::vector<Keypoints2D>> points;  // [frame][detection], internal format
  std::vector<std::vector<int>> track;           // [frame][detection]: track id, -1 not tracked
  std::vector<int> main;                         // [frame]: detection of the main performer, or -1
  std::vector<TrackInfo> tracks;                 // every track, by id
  std::vector<int> people;                       // the confirmed track ids, by first appearance: person k
};

// Maps every detection (ToInternal; errors name `where`, the frame number
// and the person's index in its frame) and tracks the frames in order.
Result<TrackedSequence> TrackSequence(const std::vector<KeypointFrame>& frames, const Camera& camera,
                                      float confidence_threshold, const TrackerOptions& options,
                                      const std::string& where);

// Input of one SequenceMotion: source[f] indexes points or is -1 (no person).
struct PersonFrames {
  std::vector<Keypoints2D> points;
  std::vector<int> source;
};

// Every frame of the sequence, showing the main performer (rule 4 of
// tracking.h), or no person where it is not detected.
PersonFrames MainPersonFrames(const TrackedSequence& tracked);
// The frames from the track's first to its last, with no person where the
// track was not matched (a bridged gap).
PersonFrames TrackFrames(const TrackedSequence& tracked, int track);

// One SequenceMotion per person, every frame appended (Finish() gives the
// BVH motion, assembler() the counts). `progress`, if set, is called after
// each batch with the frames estimated so far and the total.
using EstimateProgress = std::function<void(int done, int total)>;
// The refinement of every person's estimates: `refiner` null for none;
// `camera` the one the points were mapped with; `stats`, if set, gets one
// entry per estimated frame, person after person. With
// `estimate_proportions`, each person's segment lengths are first estimated
// from its own frames (Refiner::EstimateProportions on the networks'
// estimates) and its frames refined through them; `proportions`, if set,
// gets one fit per person (the refiner's own proportions, not estimated,
// without).
struct SequenceRefinement {
  const Refiner* refiner = nullptr;
  Camera camera;
  std::vector<RefineStats>* stats = nullptr;
  bool estimate_proportions = false;
  std::vector<ProportionFit>* proportions = nullptr;
};
Result<std::vector<SequenceMotion>> EstimateSequences(const Estimator& estimator, const TemporalOptions& options,
                                                      double fps, std::span<const PersonFrames> people,
                                                      const EstimateProgress& progress = {},
                                                      const SequenceRefinement& refinement = {});

}  // namespace mocapnet
