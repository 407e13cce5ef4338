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
// The frames of a track's gap are appended to its motion (as frames without
// a person) only when the track is matched again, so a motion ends at its
// track's last match, as TrackFrames does. Each Append is one
// AppendSequencesJob (mocapnet/multi_person.h, the sequence path of
// `mocapnet convert`) over the shares of its frames, every detection of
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
  int frames() const { return tracker_.frames(); }
  int person_frames() const { return person_frames_; }
  const Tracker& tracker() const { return tracker_; }
  // The main performer's track at the first frame that showed one (the
  // person `mocapnet convert --people main` starts with), or -1.
  int first_main() const { return first_main_; }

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
  // One person's share of an Append: its frames and which frames they are.
  struct Share {
    int track = -1;             // -1: the main performer (kMain)
    PersonFrames frames;
    std::vector<int> frame_of;  // per entry of frames.source: its frame
    std::vector<bool> shown;    // per entry: reported (a detection, or any frame in kMain)
  };
  // Tracks `frames` with `tracker` and splits them into shares; next_frame
  // (kAll, by track id) is advanced; `started` counts the tracks started.
  static std::vector<Share> Plan(PeopleMode mode, Tracker* tracker, std::vector<int>* next_frame,
                                 const DetectionFrames& frames, int* started, int* first_main);

  TrackedMotion(PeopleMode mode, TemporalOptions temporal, double fps, const PoseModel& model,
                std::shared_ptr<const Refiner> refiner, const Camera& camera);
  Person& PersonFor(int track);

  PeopleMode mode_;
  TemporalOptions temporal_;
  double fps_;
  const PoseModel* model_;
  std::shared_ptr<const Refiner> refiner_;
  Camera camera_;
  Tracker tracker_;
  std::vector<std::unique_ptr<Person>> people_;  // kMain: one; kAll: by track id (null: not started)
  bool floor_ = false;
  bool estimate_proportions_ = false;
  bool proportions_at_finish_ = false;
  std::vector<int> next_frame_;                  // kAll, by track id: the frame its motion holds next
  int person_frames_ = 0;
  int first_main_ = -1;
};

}  // namespace mocapnet::server
