#include "tracked_motion.h"

#include <algorithm>
#include <map>

namespace mocapnet::server {

Result<TrackedMotion> TrackedMotion::Create(PeopleMode mode, const TemporalOptions& temporal, double fps,
                                            const PoseModel& model, std::shared_ptr<const Refiner> refiner,
                                            const Camera& camera) {
  Result<SequenceMotion> check = SequenceMotion::Create(temporal, fps, model);
  if (!check.ok()) return check.status();
  return TrackedMotion(mode, temporal, fps, model, std::move(refiner), camera);
}

TrackedMotion::TrackedMotion(PeopleMode mode, TemporalOptions temporal, double fps, const PoseModel& model,
                             std::shared_ptr<const Refiner> refiner, const Camera& camera)
    : mode_(mode), temporal_(temporal), fps_(fps), model_(&model), refiner_(std::move(refiner)), camera_(camera),
      tracker_(TrackerOptions{}) {  // convert's tracker settings
  if (mode_ == PeopleMode::kMain) PersonFor(-1);
}

TrackedMotion::Person& TrackedMotion::PersonFor(int track) {
  const size_t slot = mode_ == PeopleMode::kMain ? 0 : static_cast<size_t>(track);
  if (people_.size() <= slot) people_.resize(slot + 1);
  if (!people_[slot]) {
    // The options were validated by Create, so this cannot fail.
    Result<SequenceMotion> motion = SequenceMotion::Create(temporal_, fps_, *model_);
    people_[slot] = std::make_unique<Person>(Person{std::move(*motion), {}});
    people_[slot]->motion.SetFloor(floor_);
  }
  return *people_[slot];
}

void TrackedMotion::SetFloor(bool on) {
  floor_ = on;
  for (const std::unique_ptr<Person>& p : people_) {
    if (p) p->motion.SetFloor(on);
  }
}

std::vector<TrackedMotion::Share> TrackedMotion::Plan(PeopleMode mode, Tracker* tracker, std::vector<int>* next_frame,
                                                      const DetectionFrames& frames, int* started, int* first_main) {
  std::vector<Share> shares;
  std::map<int, size_t> share_of;  // track -> its share
  if (mode == PeopleMode::kMain) shares.emplace_back();
  *started = 0;
  for (int f = 0; f < frames.frames(); ++f) {
    const int frame = tracker->frames();
    const size_t known = tracker->tracks().size();
    const std::vector<int> ids = tracker->Update(frames.points[f], frames.detector_ids[f]);
    *started += static_cast<int>(tracker->tracks().size() - known);
    const bool main_seen = std::find(ids.begin(), ids.end(), tracker->main_track()) != ids.end();
    if (*first_main < 0 && tracker->main_track() >= 0 && main_seen) *first_main = tracker->main_track();
    if (mode == PeopleMode::kMain) {
      // The main performer's detection, as MainPersonFrames picks it.
      Share& s = shares.front();
      const auto main = std::find(ids.begin(), ids.end(), tracker->main_track());
      const bool shown = tracker->main_track() >= 0 && main != ids.end();
      s.frames.source.push_back(shown ? static_cast<int>(s.frames.points.size()) : -1);
      if (shown) s.frames.points.push_back(frames.points[f][main - ids.begin()]);
      s.frame_of.push_back(frame);
      s.shown.push_back(true);
      continue;
    }
    if (next_frame->size() < tracker->tracks().size()) next_frame->resize(tracker->tracks().size(), -1);
    for (size_t d = 0; d < ids.size(); ++d) {
      const int t = ids[d];
      if (t < 0) continue;  // too few points to track
      int& next = (*next_frame)[t];
      if (next < 0) next = frame;  // a new track starts here
      auto [it, added] = share_of.try_emplace(t, shares.size());
      if (added) shares.push_back(Share{t, {}, {}, {}});
      Share& s = shares[it->second];
      for (; next < frame; ++next) {  // the bridged gap, known now that the track is matched again
        s.frames.source.push_back(-1);
        s.frame_of.push_back(next);
        s.shown.push_back(false);
      }
      s.frames.source.push_back(static_cast<int>(s.frames.points.size()));
      s.frames.points.push_back(frames.points[f][d]);
      s.frame_of.push_back(frame);
      s.shown.push_back(true);
      next = frame + 1;
    }
  }
  return shares;
}

int TrackedMotion::PersonFramesAdded(const DetectionFrames& frames) const {
  if (mode_ == PeopleMode::kMain) return frames.frames();
  Tracker tracker = tracker_;
  std::vector<int> next = next_frame_;
  int started = 0, first_main = first_main_;
  int added = 0;
  for (const Share& s : Plan(mode_, &tracker, &next, frames, &started, &first_main)) added += static_cast<int>(s.frames.source.size());
  return added + started;
}

std::vector<TrackedMotion::Output> TrackedMotion::Append(const DetectionFrames& frames, BatchingEstimator& batcher) {
  int started = 0;
  std::vector<Share> shares = Plan(mode_, &tracker_, &next_frame_, frames, &started, &first_main_);
  // Every person's points in one list: one forward pass serves everyone.
  std::vector<Keypoints2D> points;
  std::vector<size_t> first;
  for (const Share& s : shares) {
    first.push_back(points.size());
    points.insert(points.end(), s.frames.points.begin(), s.frames.points.end());
  }
  std::vector<Estimator::Heading> headings(points.size());
  batcher.EstimateHeadings(points, headings);
  std::vector<int> classes(points.size());
  for (size_t k = 0; k < shares.size(); ++k) {
    const size_t n = shares[k].frames.points.size();
    PersonFor(shares[k].track).motion.ChooseClasses({headings.data() + first[k], n}, {classes.data() + first[k], n});
  }
  std::vector<PoseEstimate> estimates(points.size());
  batcher.Estimate(points, estimates, classes);
  std::vector<Output> out;
  for (size_t k = 0; k < shares.size(); ++k) {
    const Share& s = shares[k];
    Person& person = PersonFor(s.track);
    const size_t n = s.frames.points.size();
    const std::span<PoseEstimate> mine{estimates.data() + first[k], n};
    const std::span<const Keypoints2D> my_points{points.data() + first[k], n};
    if (proportions_at_finish_ && refiner_) {
      const int offset = static_cast<int>(person.points.size());
      person.points.insert(person.points.end(), my_points.begin(), my_points.end());
      person.network.insert(person.network.end(), mine.begin(), mine.end());
      person.headings.insert(person.headings.end(), headings.begin() + first[k], headings.begin() + first[k] + n);
      for (int f : s.frames.source) person.source.push_back(f < 0 ? -1 : f + offset);
    }
    if (refiner_ && estimate_proportions_ && !person.fit && n > 0) {
      // Estimated before this person's frames are refined, from the networks' estimates (as EstimateSequences).
      person.fit = refiner_->EstimateProportions(my_points, camera_, mine);
      Result<std::shared_ptr<const Refiner>> own = refiner_->WithProportions(person.fit->proportions);
      if (own.ok()) person.own = *own;  // the fit keeps its factors within the valid range
    }
    if (refiner_) (person.own ? *person.own : *refiner_).RefineSequence(my_points, camera_, mine, &person.refined);
    size_t entry = 0;
    person.motion.Append(mine, s.frames.source,
                         [&](const PoseEstimate& frame, bool no_person,
                             const std::array<double, canonical::kChannelCount>* row) {
                           const size_t e = entry++;
                           if (!s.shown[e]) return;
                           Output o;
                           o.frame = s.frame_of[e];
                           o.person = s.track;
                           o.no_person = no_person;
                           o.estimate = frame;
                           if (row) o.row = *row;
                           out.push_back(std::move(o));
                         });
    if (mode_ == PeopleMode::kAll) person_frames_ += static_cast<int>(s.frames.source.size());
  }
  if (mode_ == PeopleMode::kMain) person_frames_ += frames.frames();
  person_frames_ += mode_ == PeopleMode::kAll ? started : 0;
  for (Output& o : out) o.confirmed = o.person < 0 || tracker_.confirmed(o.person);
  std::stable_sort(out.begin(), out.end(),
                   [](const Output& a, const Output& b) { return a.frame != b.frame ? a.frame < b.frame : a.person < b.person; });
  return out;
}

Motion TrackedMotion::Finish(const SequenceMotion& motion, FloorEstimate* floor,
                            std::optional<ProportionFit>* fit) const {
  const Person* owner = nullptr;
  for (const auto& p : people_) {
    if (p && &p->motion == &motion) owner = p.get();
  }
  if (!proportions_at_finish_ || !refiner_ || !owner) return motion.Finish(floor);
  // The whole sequence as EstimateSequences sees it: proportions from the
  // networks' estimates, then every frame refined in order through them.
  const ProportionFit estimated = refiner_->EstimateProportions(owner->points, camera_, owner->network);
  if (fit) *fit = estimated;
  Result<std::shared_ptr<const Refiner>> own = refiner_->WithProportions(estimated.proportions);
  std::vector<PoseEstimate> refined = owner->network;
  RefineSequenceState state;
  (own.ok() ? **own : *refiner_).RefineSequence(owner->points, camera_, refined, &state);
  Result<SequenceMotion> replay = SequenceMotion::Create(temporal_, fps_, *model_);  // validated by Create
  replay->SetFloor(motion.floor());
  std::vector<int> classes(owner->headings.size());
  replay->ChooseClasses(owner->headings, classes);  // the same hysteresis path, so the same held classes
  replay->Append(refined, owner->source);
  return replay->Finish(floor);
}

std::vector<int> TrackedMotion::confirmed() const {
  std::vector<int> out;
  if (mode_ != PeopleMode::kAll) return out;
  for (const TrackInfo& info : tracker_.tracks()) {
    if (tracker_.confirmed(info.id)) out.push_back(info.id);
  }
  return out;
}

const SequenceMotion* TrackedMotion::person(int id) const {
  if (mode_ != PeopleMode::kAll || id < 0 || static_cast<size_t>(id) >= people_.size() || !people_[id] ||
      !tracker_.confirmed(id)) {
    return nullptr;
  }
  return &people_[id]->motion;
}

}  // namespace mocapnet::server
