// TrackedMotion: the frames of a session or a one-shot conversion, tracked
// (mocapnet/tracking.h) and turned into BVH motion, as `mocapnet convert`
// does (mocapnet/multi_person.h), but any number of frames at a time.
//
//   PeopleMode::kMain  one motion with one row per frame: the main
//                      performer's detection (rule 4 of tracking.h), or no
//                      person; what `mocapnet convert --people main` writes.
//   PeopleMode::kAll   one motion per track, from its first frame to its
//                      last match (a bridged gap has no person); what
//                      `mocapnet convert --people all` writes as
//                      person-<k>.bvh, k the rank of the track among the
//                      confirmed ones (tracks.json's "track" field).
//
// A person is named by its track id: ids never change as frames arrive (a
// rank would, when an earlier track is confirmed later). Only confirmed
// tracks (observed in at least min_track_frames frames) are listed and
// have a BVH; append results show every tracked detection, with whether
// its track is confirmed yet.
//
// Each Append is one PeopleTracking::Append (mocapnet/multi_person.h, the
// tracking of `mocapnet convert`: a track's gap is appended to its motion,
// as frames without a person, only when the track is matched again, so a
// motion ends at its track's last match), then one AppendSequencesJob (the
// sequence path of `mocapnet convert`) over the shares of its frames, every detection of
// every person estimated in one batched pass (BatchingEstimator), each
// person continuing its own PersonSequence, so a person's motion equals
// EstimateSequences' however the frames are split.
//
// Person-frames (`person_frames()`): the frames every motion holds, plus one
// per track started (its tracker and filter state); the session limit bounds
// them, so memory stays within server/README.md's budget whatever the people.
//
// Thread safety: one thread at a time (a session's mutex).
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "batcher.h"
#include "mocapnet/camera.h"
#include "mocapnet/multi_person.h"
#include "mocapnet/refine.h"
#include "mocapnet/sequence_motion.h"
#include "mocapnet/tracking.h"
#include "request.h"

namespace mocapnet::server {

class TrackedMotion {
 public:
  // Validates the temporal options and fps (SequenceMotion::Create). The
  // model and the refiner (null for none) must outlive the motion; `camera`
  // is the one the points were mapped with.
  static Result<TrackedMotion> Create(PeopleMode mode, const TemporalOptions& temporal, double fps,
                                      const PoseModel& model, std::shared_ptr<const Refiner> refiner,
                                      const Camera& camera);

  // One output of an Append: `frame` counted from the first Append;
  // `person` the track id (-1 in kMain); the estimate (none for a frame
  // without a person) and the pose the motion shows (none before its first
  // estimate).
  struct Output {
    int frame = 0;
    int person = -1;
    bool confirmed = false;
    bool no_person = false;
    PoseEstimate estimate;  // as the motion reports it (held over a frame without a person)
    std::optional<std::array<double, canonical::kChannelCount>> row;
  };

  // The person-frames appending `frames` would add (tracking copies of the
  // tracker's state): for the limit check before any work.
  int PersonFramesAdded(const DetectionFrames& frames) const;
  // Tracks, estimates and appends the frames. Returns, frame by frame in
  // order: in kMain one output per frame; in kAll one per tracked
  // detection, by track id.
  std::vector<Output> Append(const DetectionFrames& frames, BatchingEstimator& batcher);

  // Every person's motion stands on its floor (SequenceMotion::SetFloor),
  // those that start later too.
  void SetFloor(bool on);
  // With a refiner: each person's segment lengths are estimated
  // (Refiner::EstimateProportions) from the frames of the first Append that
  // holds that person, and the person is refined through them from then on.
  // With the whole sequence in one Append (/v1/bvh) that is what `mocapnet
  // convert --proportions auto` does. Call before the first Append.
  void SetEstimateProportions(bool on) { estimate_proportions_ = on; }
  // Sessions ("proportions": "auto"): the live rows are refined through the
  // refiner's own lengths; the complete BVH (Finish) is refined again
  // through each person's lengths estimated from all its frames so far,
  // which is what `mocapnet convert --proportions auto` does with the same
  // frames. Keeps every person's points, network estimates and headings
  // (about 2 KB per person-frame). Call before the first Append.
  void SetProportionsAtFinish(bool on) { proportions_at_finish_ = on; }
  // The complete BVH motion of `motion` (main() or person(id)) as above;
  // `fit`, if set, gets the proportions estimated for it (when estimated).
  Motion Finish(const SequenceMotion& motion, FloorEstimate* floor, std::optional<ProportionFit>* fit = nullptr) const;
  // The main person's fit (kMain), once estimated.
  const std::optional<ProportionFit>& main_proportions() const { return people_.front()->sequence.fit; }
  PeopleMode mode() const { return mode_; }
  int frames() const { return tracking_.tracker().frames(); }
  int person_frames() const { return person_frames_; }
  const Tracker& tracker() const { return tracking_.tracker(); }
  // PeopleTracking::first_main.
  int first_main() const { return tracking_.first_main(); }

  // kMain: the motion.
  const SequenceMotion& main() const { return people_.front()->sequence.motion; }
  // kAll: the confirmed track ids, by first appearance.
  std::vector<int> confirmed() const;
  // kAll: a confirmed track's motion, or nullptr.
  const SequenceMotion* person(int id) const;

 private:
  struct Person {
    PersonSequence sequence;
    // SetProportionsAtFinish: every frame as appended, the networks' estimates unrefined.
    PersonFrames recorded;
    std::vector<PoseEstimate> network;
    std::vector<Estimator::Heading> headings;
  };
  // Tracks `frames` with `tracking`: the shares of this mode (the main
  // one, or one per track); `started` counts the tracks started.
  static std::vector<PersonShare> Track(PeopleMode mode, PeopleTracking* tracking, const DetectionFrames& frames,
                                        int* started);

  TrackedMotion(PeopleMode mode, TemporalOptions temporal, double fps, const PoseModel& model,
                std::shared_ptr<const Refiner> refiner, const Camera& camera);
  Person& PersonFor(int track);

  PeopleMode mode_;
  TemporalOptions temporal_;
  double fps_;
  const PoseModel* model_;
  std::shared_ptr<const Refiner> refiner_;
  Camera camera_;
  PeopleTracking tracking_;
  std::vector<std::unique_ptr<Person>> people_;  // kMain: one; kAll: by track id (null: not started)
  bool floor_ = false;
  bool estimate_proportions_ = false;
  bool proportions_at_finish_ = false;
  int person_frames_ = 0;
};

}  // namespace mocapnet::server
