#include "mocapnet/multi_person.h"

#include <algorithm>

namespace mocapnet {

Status MapPeopleJob::Validate() const {
  if (Status s = camera.Validate(); !s.ok()) return s.WithContext(source + ": camera");
  // A threshold of 0 would turn OpenPose's "not found" (0, 0, 0) into a visible point.
  if (!(confidence_threshold > 0.0f && confidence_threshold <= 1.0f)) {
    return Status::InvalidArgument(source + ": confidence threshold " + std::to_string(confidence_threshold) +
                                   " must be in (0, 1]");
  }
  return Status::Ok();
}

Result<PeopleFrames> MapPeopleJob::Run() const {
  MOCAPNET_RETURN_IF_ERROR(Validate());
  PeopleFrames out;
  out.frame_numbers.reserve(frames.size());
  out.points.reserve(frames.size());
  out.detector_ids.reserve(frames.size());
  for (size_t f = 0; f < frames.size(); ++f) {
    const KeypointFrame& frame = frames[f];
    if (frame.people.size() > static_cast<size_t>(kMaxPeoplePerFrame)) {
      return Status::InvalidArgument(source + " frame " + std::to_string(frame.frame_number) + " has " +
                                     std::to_string(frame.people.size()) + " people; at most " +
                                     std::to_string(kMaxPeoplePerFrame) + " per frame");
    }
    std::vector<Keypoints2D> points;
    std::vector<int> ids;
    for (size_t k = 0; k < frame.people.size(); ++k) {
      const std::string where = name ? name(f, k)
                                     : source + " frame " + std::to_string(frame.frame_number) + " person " +
                                           std::to_string(k);
      Result<Keypoints2D> p = ToInternal(frame.people[k], camera, confidence_threshold, where);
      if (!p.ok()) return p.status();
      points.push_back(*p);
      ids.push_back(frame.people[k].detector_id);
    }
    out.frame_numbers.push_back(frame.frame_number);
    out.points.push_back(std::move(points));
    out.detector_ids.push_back(std::move(ids));
  }
  return out;
}

Result<PeopleTracking> PeopleTracking::Create(const TrackerOptions& options) {
  MOCAPNET_RETURN_IF_ERROR(ValidateTrackerOptions(options));
  return PeopleTracking(options);
}

namespace {

Status ValidateShape(const PeopleFrames& people) {
  const size_t n = people.points.size();
  if (people.detector_ids.size() != n) {
    return Status::InvalidArgument("people frames: " + std::to_string(n) + " frames of points and " +
                                   std::to_string(people.detector_ids.size()) + " of detector ids");
  }
  for (size_t f = 0; f < n; ++f) {
    if (people.detector_ids[f].size() != people.points[f].size()) {
      return Status::InvalidArgument("people frames: frame " + std::to_string(f) + " has " +
                                     std::to_string(people.points[f].size()) + " detections and " +
                                     std::to_string(people.detector_ids[f].size()) + " detector ids");
    }
  }
  return Status::Ok();
}

// Appends one entry to a share: a frame showing `point`, or none (null).
void AddEntry(PersonShare* share, int frame, const Keypoints2D* point, bool shown) {
  share->frames.source.push_back(point ? static_cast<int>(share->frames.points.size()) : -1);
  if (point) share->frames.points.push_back(*point);
  share->frame_of.push_back(frame);
  share->shown.push_back(shown);
}

}  // namespace

Result<TrackedFrames> PeopleTracking::Append(const PeopleFrames& frames) {
  MOCAPNET_RETURN_IF_ERROR(ValidateShape(frames));
  TrackedFrames out;
  std::vector<size_t> share_of;  // by track id: its share + 1, 0 none yet
  for (int f = 0; f < frames.frames(); ++f) {
    const int frame = tracker_.frames();
    std::vector<int> ids = tracker_.Update(frames.points[f], frames.detector_ids[f]);
    const int main_track = tracker_.main_track();
    const auto main = std::find(ids.begin(), ids.end(), main_track);
    const int main_detection = main_track >= 0 && main != ids.end() ? static_cast<int>(main - ids.begin()) : -1;
    if (first_main_ < 0 && main_detection >= 0) first_main_ = main_track;
    AddEntry(&out.main_share, frame, main_detection >= 0 ? &frames.points[f][main_detection] : nullptr, true);
    if (next_frame_.size() < tracker_.tracks().size()) next_frame_.resize(tracker_.tracks().size(), -1);
    if (share_of.size() < tracker_.tracks().size()) share_of.resize(tracker_.tracks().size(), 0);
    for (size_t d = 0; d < ids.size(); ++d) {
      const int t = ids[d];
      if (t < 0) continue;  // too few points to track
      int& next = next_frame_[t];
      if (next < 0) next = frame;  // a new track starts here
      if (share_of[t] == 0) {
        out.shares.push_back(PersonShare{t, {}, {}, {}});
        share_of[t] = out.shares.size();
      }
      PersonShare& share = out.shares[share_of[t] - 1];
      for (; next < frame; ++next) AddEntry(&share, next, nullptr, false);  // the bridged gap, known now
      AddEntry(&share, frame, &frames.points[f][d], true);
      next = frame + 1;
    }
    out.main.push_back(main_detection);
    out.track.push_back(std::move(ids));
  }
  return out;
}

Result<TrackedSequence> TrackSequence(PeopleFrames people, const TrackerOptions& options) {
  Result<PeopleTracking> tracking = PeopleTracking::Create(options);
  if (!tracking.ok()) return tracking.status();
  const size_t n = people.points.size();
  if (!people.frame_numbers.empty() && people.frame_numbers.size() != n) {
    return Status::InvalidArgument("people frames: " + std::to_string(n) + " frames of points and " +
                                   std::to_string(people.frame_numbers.size()) + " frame numbers");
  }
  Result<TrackedFrames> tracked = tracking->Append(people);
  if (!tracked.ok()) return tracked.status();
  TrackedSequence out;
  for (size_t f = 0; f < n; ++f) {
    out.frame_numbers.push_back(people.frame_numbers.empty() ? static_cast<int>(f) : people.frame_numbers[f]);
  }
  out.track = std::move(tracked->track);
  out.main = std::move(tracked->main);
  out.tracks = tracking->tracker().tracks();
  for (const TrackInfo& info : out.tracks) {
    if (tracking->tracker().confirmed(info.id)) out.people.push_back(info.id);  // ids are in order of first appearance
  }
  out.first_main = tracking->first_main();
  out.main_frames = std::move(tracked->main_share.frames);
  out.track_frames.resize(out.tracks.size());
  for (PersonShare& share : tracked->shares) out.track_frames[share.track] = std::move(share.frames);
  return out;
}

Result<TrackedSequence> TrackSequence(const std::vector<KeypointFrame>& frames, const Camera& camera,
                                      float confidence_threshold, const TrackerOptions& options,
                                      const std::string& where) {
  // Options first, as before: a bad option fails before any frame is read.
  MOCAPNET_RETURN_IF_ERROR(ValidateTrackerOptions(options));
  Result<PeopleFrames> people = MapPeopleJob{frames, camera, confidence_threshold, where, {}}.Run();
  if (!people.ok()) return people.status();
  return TrackSequence(std::move(*people), options);
}

void LocalSequenceEstimator::EstimateHeadings(std::span<const Keypoints2D> frames, std::span<Estimator::Heading> out) {
  for (size_t at = 0; at < frames.size(); at += kSequenceBatch) {
    const size_t n = std::min<size_t>(kSequenceBatch, frames.size() - at);
    estimator_.EstimateHeadings(frames.subspan(at, n), out.subspan(at, n), &ws_);
  }
}

void LocalSequenceEstimator::Estimate(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out,
                                      std::span<const int> classes) {
  for (size_t at = 0; at < frames.size(); at += kSequenceBatch) {
    const size_t n = std::min<size_t>(kSequenceBatch, frames.size() - at);
    estimator_.Estimate(frames.subspan(at, n), out.subspan(at, n), &ws_,
                        classes.empty() ? classes : classes.subspan(at, n));
    if (progress_) progress_(static_cast<int>(at + n), static_cast<int>(frames.size()));
  }
}

Result<PersonSequence> PersonSequence::Create(const TemporalOptions& options, double fps, const PoseModel& model) {
  Result<SequenceMotion> motion = SequenceMotion::Create(options, fps, model);
  if (!motion.ok()) return motion.status();
  return PersonSequence{std::move(*motion), {}, nullptr, std::nullopt};
}

Status AppendSequencesJob::Validate() const {
  if (!estimator) return Status::InvalidArgument("sequence job: no estimator");
  if (people.size() != frames.size()) {
    return Status::InvalidArgument("sequence job: " + std::to_string(frames.size()) + " people's frames for " +
                                   std::to_string(people.size()) + " sequences");
  }
  if (estimate_proportions && !refiner) {
    return Status::InvalidArgument("sequence job: estimating proportions needs a refiner");
  }
  for (size_t k = 0; k < people.size(); ++k) {
    const std::string who = "sequence job: person " + std::to_string(k);
    if (!people[k]) return Status::InvalidArgument(who + " has no sequence");
    if (std::find(people.begin(), people.begin() + k, people[k]) != people.begin() + k) {
      return Status::InvalidArgument(who + " has the sequence of an earlier person");
    }
    int next = 0;
    for (size_t f = 0; f < frames[k].source.size(); ++f) {
      const int s = frames[k].source[f];
      if (s == -1) continue;
      if (s != next) {
        return Status::InvalidArgument(who + " frame " + std::to_string(f) + " shows point " + std::to_string(s) +
                                       ", expected -1 or " + std::to_string(next) + " (each point once, in order)");
      }
      ++next;
    }
    if (static_cast<size_t>(next) != frames[k].points.size()) {
      return Status::InvalidArgument(who + " has " + std::to_string(frames[k].points.size()) + " points, " +
                                     std::to_string(next) + " of them shown");
    }
  }
  return Status::Ok();
}

Status AppendSequencesJob::Run() const {
  MOCAPNET_RETURN_IF_ERROR(Validate());
  // All people's points in one list, so each batch serves everyone.
  std::vector<Keypoints2D> points;
  std::vector<size_t> first;  // per person: its first entry in points
  for (const PersonFrames& p : frames) {
    first.push_back(points.size());
    points.insert(points.end(), p.points.begin(), p.points.end());
  }
  std::vector<Estimator::Heading> headings(points.size());
  estimator->EstimateHeadings(points, headings);
  std::vector<int> classes(points.size());
  for (size_t k = 0; k < people.size(); ++k) {
    const size_t n = frames[k].points.size();
    people[k]->motion.ChooseClasses({headings.data() + first[k], n}, {classes.data() + first[k], n});
  }
  std::vector<PoseEstimate> estimates(points.size());
  estimator->Estimate(points, estimates, classes);
  std::vector<RefineStats> refined(refiner ? points.size() : 0);
  for (size_t k = 0; k < people.size(); ++k) {
    PersonSequence& person = *people[k];
    const size_t n = frames[k].points.size();
    const std::span<const Keypoints2D> person_points(points.data() + first[k], n);
    const std::span<PoseEstimate> person_estimates(estimates.data() + first[k], n);
    if (on_estimated) on_estimated(k, {headings.data() + first[k], n}, person_estimates);
    if (refiner) {
      if (estimate_proportions && !person.fit && n > 0) {
        // From the networks' estimates, before this person's frames are refined.
        person.fit = refiner->EstimateProportions(person_points, camera, person_estimates);
        Result<std::shared_ptr<const Refiner>> own = refiner->WithProportions(person.fit->proportions);
        if (!own.ok()) return own.status();
        person.own = *own;
      }
      // Each person's frames pulled toward its own previous frame.
      (person.own ? *person.own : *refiner)
          .RefineSequence(person_points, camera, person_estimates, &person.refined, {refined.data() + first[k], n});
    }
    SequenceMotion::FrameCallback report;
    size_t entry = 0;
    if (on_frame) {
      report = [&](const PoseEstimate& frame, bool no_person, const std::array<double, canonical::kChannelCount>* pose) {
        on_frame(k, entry++, frame, no_person, pose);
      };
    }
    person.motion.Append(person_estimates, frames[k].source, report);
  }
  if (stats) *stats = std::move(refined);
  return Status::Ok();
}

Result<std::vector<SequenceMotion>> EstimateSequences(const Estimator& estimator, const TemporalOptions& options,
                                                      double fps, std::span<const PersonFrames> people,
                                                      const EstimateProgress& progress,
                                                      const SequenceRefinement& refinement) {
  std::vector<PersonSequence> sequences;
  for (size_t k = 0; k < people.size(); ++k) {
    Result<PersonSequence> s = PersonSequence::Create(options, fps, estimator.model());
    if (!s.ok()) return s.status();
    sequences.push_back(std::move(*s));
  }
  std::vector<PersonSequence*> each;
  for (PersonSequence& s : sequences) each.push_back(&s);
  LocalSequenceEstimator local(estimator, progress);
  AppendSequencesJob job;
  job.estimator = &local;
  job.frames = people;
  job.people = each;
  job.refiner = refinement.refiner;
  job.camera = refinement.camera;
  job.estimate_proportions = refinement.refiner && refinement.estimate_proportions;
  job.stats = refinement.stats;
  MOCAPNET_RETURN_IF_ERROR(job.Run());
  if (refinement.refiner && refinement.proportions) {
    refinement.proportions->clear();
    for (const PersonSequence& s : sequences) {
      refinement.proportions->push_back(s.fit.value_or(ProportionFit{refinement.refiner->proportions()}));
    }
  }
  std::vector<SequenceMotion> motions;
  for (PersonSequence& s : sequences) motions.push_back(std::move(s.motion));
  return motions;
}

}  // namespace mocapnet
