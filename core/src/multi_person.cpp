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

Result<TrackedSequence> TrackSequence(PeopleFrames people, const TrackerOptions& options) {
  MOCAPNET_RETURN_IF_ERROR(ValidateTrackerOptions(options));
  const size_t n = people.points.size();
  if (people.detector_ids.size() != n || (!people.frame_numbers.empty() && people.frame_numbers.size() != n)) {
    return Status::InvalidArgument("people frames: " + std::to_string(n) + " frames of points, " +
                                   std::to_string(people.detector_ids.size()) + " of detector ids and " +
                                   std::to_string(people.frame_numbers.size()) + " frame numbers");
  }
  TrackedSequence out;
  Tracker tracker(options);
  for (size_t f = 0; f < n; ++f) {
    if (people.detector_ids[f].size() != people.points[f].size()) {
      return Status::InvalidArgument("people frames: frame " + std::to_string(f) + " has " +
                                     std::to_string(people.points[f].size()) + " detections and " +
                                     std::to_string(people.detector_ids[f].size()) + " detector ids");
    }
    std::vector<int> track = tracker.Update(people.points[f], people.detector_ids[f]);
    const auto main = std::find(track.begin(), track.end(), tracker.main_track());
    out.main.push_back(tracker.main_track() >= 0 && main != track.end() ? static_cast<int>(main - track.begin()) : -1);
    out.frame_numbers.push_back(people.frame_numbers.empty() ? static_cast<int>(f) : people.frame_numbers[f]);
    out.track.push_back(std::move(track));
  }
  out.points = std::move(people.points);
  out.tracks = tracker.tracks();
  for (const TrackInfo& info : out.tracks) {
    if (tracker.confirmed(info.id)) out.people.push_back(info.id);  // ids are in order of first appearance
  }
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

PersonFrames MainPersonFrames(const TrackedSequence& tracked) {
  PersonFrames out;
  for (size_t f = 0; f < tracked.main.size(); ++f) {
    if (tracked.main[f] < 0) {
      out.source.push_back(-1);
      continue;
    }
    out.source.push_back(static_cast<int>(out.points.size()));
    out.points.push_back(tracked.points[f][tracked.main[f]]);
  }
  return out;
}

PersonFrames TrackFrames(const TrackedSequence& tracked, int track) {
  PersonFrames out;
  const TrackInfo& info = tracked.tracks.at(track);
  for (int f = info.first_frame; f <= info.last_frame; ++f) {
    const std::vector<int>& ids = tracked.track[f];
    const auto it = std::find(ids.begin(), ids.end(), track);
    if (it == ids.end()) {
      out.source.push_back(-1);
      continue;
    }
    out.source.push_back(static_cast<int>(out.points.size()));
    out.points.push_back(tracked.points[f][it - ids.begin()]);
  }
  return out;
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
