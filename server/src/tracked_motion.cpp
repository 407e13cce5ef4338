#include "tracked_motion.h"

#include <algorithm>
#include <cassert>

namespace mocapnet::server {

namespace {

// The sequence path's networks: the server's batcher.
class Batched final : public SequenceEstimator {
 public:
  explicit Batched(BatchingEstimator& batcher) : batcher_(batcher) {}
  const PoseModel& model() const override { return batcher_.estimator().model(); }
  void EstimateHeadings(std::span<const Keypoints2D> frames, std::span<Estimator::Heading> out) override {
    batcher_.EstimateHeadings(frames, out);
  }
  void Estimate(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out, std::span<const int> classes) override {
    batcher_.Estimate(frames, out, classes);
  }

 private:
  BatchingEstimator& batcher_;
};

// The networks' results recorded as a person's frames were appended,
// replayed: the same frames give the same headings, and with the classes
// the same hysteresis chooses again, the same estimates.
class Replayed final : public SequenceEstimator {
 public:
  Replayed(const PoseModel& model, std::span<const Estimator::Heading> headings, std::span<const PoseEstimate> network)
      : model_(model), headings_(headings), network_(network) {}
  const PoseModel& model() const override { return model_; }
  void EstimateHeadings(std::span<const Keypoints2D> frames, std::span<Estimator::Heading> out) override {
    (void)frames;  // the recorded ones, one heading each
    std::copy_n(headings_.begin(), std::min(out.size(), headings_.size()), out.begin());
  }
  void Estimate(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out, std::span<const int> classes) override {
    (void)frames, (void)classes;  // estimated with the classes the replay chooses again
    std::copy_n(network_.begin(), std::min(out.size(), network_.size()), out.begin());
  }

 private:
  const PoseModel& model_;
  std::span<const Estimator::Heading> headings_;
  std::span<const PoseEstimate> network_;
};

}  // namespace

Result<TrackedMotion> TrackedMotion::Create(PeopleMode mode, const TemporalOptions& temporal, double fps,
                                            const PoseModel& model, std::shared_ptr<const Refiner> refiner,
                                            const Camera& camera) {
  Result<PersonSequence> check = PersonSequence::Create(temporal, fps, model);
  if (!check.ok()) return check.status();
  return TrackedMotion(mode, temporal, fps, model, std::move(refiner), camera);
}

TrackedMotion::TrackedMotion(PeopleMode mode, TemporalOptions temporal, double fps, const PoseModel& model,
                             std::shared_ptr<const Refiner> refiner, const Camera& camera)
    : mode_(mode), temporal_(temporal), fps_(fps), model_(&model), refiner_(std::move(refiner)), camera_(camera),
      tracking_(*PeopleTracking::Create(TrackerOptions{})) {  // convert's tracker settings: valid
  if (mode_ == PeopleMode::kMain) PersonFor(-1);
}

TrackedMotion::Person& TrackedMotion::PersonFor(int track) {
  const size_t slot = mode_ == PeopleMode::kMain ? 0 : static_cast<size_t>(track);
  if (people_.size() <= slot) people_.resize(slot + 1);
  if (!people_[slot]) {
    // The options were validated by Create, so this cannot fail.
    Result<PersonSequence> sequence = PersonSequence::Create(temporal_, fps_, *model_);
    people_[slot] = std::make_unique<Person>(Person{std::move(*sequence), {}, {}, {}});
    people_[slot]->sequence.motion.SetFloor(floor_);
  }
  return *people_[slot];
}

void TrackedMotion::SetFloor(bool on) {
  floor_ = on;
  for (const std::unique_ptr<Person>& p : people_) {
    if (p) p->sequence.motion.SetFloor(on);
  }
}

std::vector<PersonShare> TrackedMotion::Track(PeopleMode mode, PeopleTracking* tracking, const DetectionFrames& frames,
                                              int* started) {
  const size_t known = tracking->tracker().tracks().size();
  // ParseDetections' frames have one detector id per detection, so this cannot fail.
  Result<TrackedFrames> tracked = tracking->Append(frames);
  assert(tracked.ok());
  *started = static_cast<int>(tracking->tracker().tracks().size() - known);
  if (mode == PeopleMode::kAll) return std::move(tracked->shares);
  std::vector<PersonShare> main;
  main.push_back(std::move(tracked->main_share));
  return main;
}

int TrackedMotion::PersonFramesAdded(const DetectionFrames& frames) const {
  if (mode_ == PeopleMode::kMain) return frames.frames();
  PeopleTracking tracking = tracking_;
  int started = 0;
  int added = 0;
  for (const PersonShare& s : Track(mode_, &tracking, frames, &started)) added += static_cast<int>(s.frames.source.size());
  return added + started;
}

std::vector<TrackedMotion::Output> TrackedMotion::Append(const DetectionFrames& frames, BatchingEstimator& batcher) {
  int started = 0;
  std::vector<PersonShare> shares = Track(mode_, &tracking_, frames, &started);
  std::vector<PersonFrames> inputs;
  std::vector<PersonSequence*> sequences;
  std::vector<Person*> owners;
  for (PersonShare& s : shares) {
    inputs.push_back(std::move(s.frames));
    owners.push_back(&PersonFor(s.track));
    sequences.push_back(&owners.back()->sequence);
  }
  std::vector<Output> out;
  Batched networks(batcher);
  AppendSequencesJob job;
  job.estimator = &networks;
  job.frames = inputs;
  job.people = sequences;
  job.refiner = refiner_.get();
  job.camera = camera_;
  job.estimate_proportions = refiner_ && estimate_proportions_;
  if (proportions_at_finish_ && refiner_) {
    job.on_estimated = [&](size_t k, std::span<const Estimator::Heading> headings, std::span<const PoseEstimate> network) {
      Person& person = *owners[k];
      PersonFrames& recorded = person.recorded;
      const int offset = static_cast<int>(recorded.points.size());
      recorded.points.insert(recorded.points.end(), inputs[k].points.begin(), inputs[k].points.end());
      for (int f : inputs[k].source) recorded.source.push_back(f < 0 ? -1 : f + offset);
      person.network.insert(person.network.end(), network.begin(), network.end());
      person.headings.insert(person.headings.end(), headings.begin(), headings.end());
    };
  }
  job.on_frame = [&](size_t k, size_t entry, const PoseEstimate& frame, bool no_person,
                     const std::array<double, canonical::kChannelCount>* row) {
    const PersonShare& s = shares[k];
    if (!s.shown[entry]) return;
    Output o;
    o.frame = s.frame_of[entry];
    o.person = s.track;
    o.no_person = no_person;
    o.estimate = frame;
    if (row) o.row = *row;
    out.push_back(std::move(o));
  };
  // Valid by construction (PeopleTracking's shares, one sequence per track), so this cannot fail.
  const Status appended = job.Run();
  assert(appended.ok());
  (void)appended;
  for (const PersonFrames& p : inputs) {
    if (mode_ == PeopleMode::kAll) person_frames_ += static_cast<int>(p.source.size());
  }
  if (mode_ == PeopleMode::kMain) person_frames_ += frames.frames();
  person_frames_ += mode_ == PeopleMode::kAll ? started : 0;
  for (Output& o : out) o.confirmed = o.person < 0 || tracker().confirmed(o.person);
  std::stable_sort(out.begin(), out.end(),
                   [](const Output& a, const Output& b) { return a.frame != b.frame ? a.frame < b.frame : a.person < b.person; });
  return out;
}

Motion TrackedMotion::Finish(const SequenceMotion& motion, FloorEstimate* floor,
                            std::optional<ProportionFit>* fit) const {
  const Person* owner = nullptr;
  for (const auto& p : people_) {
    if (p && &p->sequence.motion == &motion) owner = p.get();
  }
  if (!proportions_at_finish_ || !refiner_ || !owner) return motion.Finish(floor);
  // The whole sequence again through the sequence path, as EstimateSequences
  // sees it: proportions from the networks' estimates, then every frame
  // refined in order through them, filtered and appended.
  Result<PersonSequence> replay = PersonSequence::Create(temporal_, fps_, *model_);  // validated by Create
  replay->motion.SetFloor(motion.floor());
  Replayed networks(*model_, owner->headings, owner->network);
  PersonSequence* const sequence = &*replay;
  AppendSequencesJob job;
  job.estimator = &networks;
  job.frames = {&owner->recorded, 1};
  job.people = {&sequence, 1};
  job.refiner = refiner_.get();
  job.camera = camera_;
  job.estimate_proportions = true;
  const Status replayed = job.Run();  // the frames as recorded: valid
  assert(replayed.ok());
  (void)replayed;
  if (fit && replay->fit) *fit = *replay->fit;
  return replay->motion.Finish(floor);
}

std::vector<int> TrackedMotion::confirmed() const {
  std::vector<int> out;
  if (mode_ != PeopleMode::kAll) return out;
  for (const TrackInfo& info : tracker().tracks()) {
    if (tracker().confirmed(info.id)) out.push_back(info.id);
  }
  return out;
}

const SequenceMotion* TrackedMotion::person(int id) const {
  if (mode_ != PeopleMode::kAll || id < 0 || static_cast<size_t>(id) >= people_.size() || !people_[id] ||
      !tracker().confirmed(id)) {
    return nullptr;
  }
  return &people_[id]->sequence.motion;
}

}  // namespace mocapnet::server
