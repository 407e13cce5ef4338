#include "mocapnet/multi_person.h"

#include <algorithm>

namespace mocapnet {

Result<TrackedSequence> TrackSequence(const std::vector<KeypointFrame>& frames, const Camera& camera,
                                      float confidence_threshold, const TrackerOptions& options,
                                      const std::string& where) {
  MOCAPNET_RETURN_IF_ERROR(ValidateTrackerOptions(options));
  TrackedSequence out;
  Tracker tracker(options);
  for (const KeypointFrame& frame : frames) {
    std::vector<Keypoints2D> points;
    std::vector<int> ids;
    for (size_t k = 0; k < frame.people.size(); ++k) {
      Result<Keypoints2D> p = ToInternal(frame.people[k], camera, confidence_threshold,
                                         where + " frame " + std::to_string(frame.frame_number) + " person " +
                                             std::to_string(k));
      if (!p.ok()) return p.status();
      points.push_back(*p);
      ids.push_back(frame.people[k].detector_id);
    }
    std::vector<int> track = tracker.Update(points, ids);
    const auto main = std::find(track.begin(), track.end(), tracker.main_track());
    out.main.push_back(tracker.main_track() >= 0 && main != track.end() ? static_cast<int>(main - track.begin()) : -1);
    out.frame_numbers.push_back(frame.frame_number);
    out.points.push_back(std::move(points));
    out.track.push_back(std::move(track));
  }
  out.tracks = tracker.tracks();
  for (const TrackInfo& info : out.tracks) {
    if (tracker.confirmed(info.id)) out.people.push_back(info.id);  // ids are in order of first appearance
  }
  return out;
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

Result<std::vector<SequenceMotion>> EstimateSequences(const Estimator& estimator, const TemporalOptions& options,
                                                      double fps, std::span<const PersonFrames> people,
                                                      const EstimateProgress& progress,
                                                      const SequenceRefinement& refinement) {
  // All people's points in one list, so each batch serves everyone.
  std::vector<Keypoints2D> points;
  std::vector<size_t> first;  // per person: its first entry in points
  for (const PersonFrames& p : people) {
    first.push_back(points.size());
    points.insert(points.end(), p.points.begin(), p.points.end());
  }
  Estimator::Workspace ws;
  std::vector<Estimator::Heading> headings(points.size());
  for (size_t at = 0; at < points.size(); at += kSequenceBatch) {
    const size_t n = std::min<size_t>(kSequenceBatch, points.size() - at);
    estimator.EstimateHeadings({points.data() + at, n}, {headings.data() + at, n}, &ws);
  }
  std::vector<SequenceMotion> motions;
  std::vector<int> classes(points.size());
  for (size_t k = 0; k < people.size(); ++k) {
    Result<SequenceMotion> motion = SequenceMotion::Create(options, fps, estimator.model());
    if (!motion.ok()) return motion.status();
    const size_t n = people[k].points.size();
    motion->ChooseClasses({headings.data() + first[k], n}, {classes.data() + first[k], n});
    motions.push_back(std::move(*motion));
  }
  std::vector<PoseEstimate> estimates(points.size());
  for (size_t at = 0; at < points.size(); at += kSequenceBatch) {
    const size_t n = std::min<size_t>(kSequenceBatch, points.size() - at);
    estimator.Estimate({points.data() + at, n}, {estimates.data() + at, n}, &ws, {classes.data() + at, n});
    if (progress) progress(static_cast<int>(at + n), static_cast<int>(points.size()));
  }
  if (refinement.refiner) {
    std::vector<RefineStats> stats(points.size());
    std::vector<ProportionFit> fits(people.size());
    for (size_t k = 0; k < people.size(); ++k) {
      const size_t n = people[k].points.size();
      const std::span<const Keypoints2D> person_points(points.data() + first[k], n);
      const std::span<PoseEstimate> person_estimates(estimates.data() + first[k], n);
      std::shared_ptr<const Refiner> own;  // the refiner through this person's own proportions
      fits[k].proportions = refinement.refiner->proportions();
      if (refinement.estimate_proportions) {
        fits[k] = refinement.refiner->EstimateProportions(person_points, refinement.camera, person_estimates);
        Result<std::shared_ptr<const Refiner>> r = refinement.refiner->WithProportions(fits[k].proportions);
        if (!r.ok()) return r.status();
        own = *r;
      }
      const Refiner& refiner = own ? *own : *refinement.refiner;
      RefineSequenceState state;  // each person's frames pulled toward its own previous frame
      refiner.RefineSequence(person_points, refinement.camera, person_estimates, &state, {stats.data() + first[k], n});
    }
    if (refinement.stats) *refinement.stats = std::move(stats);
    if (refinement.proportions) *refinement.proportions = std::move(fits);
  }
  for (size_t k = 0; k < people.size(); ++k) {
    motions[k].Append({estimates.data() + first[k], people[k].points.size()}, people[k].source);
  }
  return motions;
}

}  // namespace mocapnet
