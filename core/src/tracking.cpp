#include "mocapnet/tracking.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>

#include "mocapnet/assignment.h"

namespace mocapnet {

namespace {

using keypoints::kBodyPoints;

// Neck to midhip, or 0 when either is hidden.
double TorsoLength(const Keypoints2D& p) {
  if (!p.visible(keypoints::kNeck) || !p.visible(keypoints::kMidHip)) return 0;
  return std::hypot(p.u(keypoints::kNeck) - p.u(keypoints::kMidHip), p.v(keypoints::kNeck) - p.v(keypoints::kMidHip));
}

int VisibleBodyPoints(const Keypoints2D& p) {
  int n = 0;
  for (int i = 0; i < kBodyPoints; ++i) n += p.visible(i);
  return n;
}

struct Box {
  double min_u = 1e300, min_v = 1e300, max_u = -1e300, max_v = -1e300;
  double centre_u() const { return 0.5 * (min_u + max_u); }
  double centre_v() const { return 0.5 * (min_v + max_v); }
  double height() const { return max_v - min_v; }
};

Box BodyBox(const Keypoints2D& p) {
  Box box;
  for (int i = 0; i < kBodyPoints; ++i) {
    if (!p.visible(i)) continue;
    box.min_u = std::min<double>(box.min_u, p.u(i));
    box.max_u = std::max<double>(box.max_u, p.u(i));
    box.min_v = std::min<double>(box.min_v, p.v(i));
    box.max_v = std::max<double>(box.max_v, p.v(i));
  }
  return box;
}

// The track's size unit: its torso, else a third of its box height (a
// standing person's torso is about that), never 0.
double Scale(double torso, const Keypoints2D& last) {
  if (torso > 0) return torso;
  return std::max(BodyBox(last).height() / 3, 1e-3);
}

}  // namespace

Status ValidateTrackerOptions(const TrackerOptions& o) {
  if (!(o.max_cost > 0) || !std::isfinite(o.max_cost)) {
    return Status::InvalidArgument("max_cost must be a finite number > 0, got " + std::to_string(o.max_cost));
  }
  if (o.max_gap_frames < 0) return Status::InvalidArgument("max_gap_frames must be >= 0, got " + std::to_string(o.max_gap_frames));
  if (o.min_track_frames < 1) {
    return Status::InvalidArgument("min_track_frames must be >= 1, got " + std::to_string(o.min_track_frames));
  }
  if (o.min_points < 1 || o.min_points > kBodyPoints) {
    return Status::InvalidArgument("min_points must be in [1, 25], got " + std::to_string(o.min_points));
  }
  return Status::Ok();
}

double MainPersonScore(const Keypoints2D& person) {
  const Box box = BodyBox(person);
  if (box.max_u < box.min_u) return -1e300;
  return box.height() - 0.5 * std::hypot(box.centre_u(), box.centre_v());
}

Tracker::Tracker(const TrackerOptions& options) : options_(options) {}

double Tracker::Cost(const State& track, int frames_since, const Keypoints2D& detection) const {
  const double du = track.velocity[0] * frames_since, dv = track.velocity[1] * frames_since;
  const double scale = Scale(track.torso, track.last);
  // The common points, those the track saw at its last match first: a
  // point carried along while hidden is only as good as the guess that moved it.
  std::array<bool, kBodyPoints> use{};
  int common = 0;
  for (int pass = 0; pass < 2 && common < kMinCommonPoints; ++pass) {
    common = 0;
    for (int i = 0; i < kBodyPoints; ++i) {
      use[i] = track.last.visible(i) && detection.visible(i) && (pass == 1 || track.age[i] == 0);
      common += use[i];
    }
  }
  double cost;
  if (common >= kMinCommonPoints) {
    double sum = 0, cu = 0, cv = 0, tu = 0, tv = 0;
    for (int i = 0; i < kBodyPoints; ++i) {
      if (!use[i]) continue;
      sum += std::hypot(detection.u(i) - (track.last.u(i) + du), detection.v(i) - (track.last.v(i) + dv));
      cu += detection.u(i), cv += detection.v(i), tu += track.last.u(i), tv += track.last.v(i);
    }
    cost = sum / common / scale;
    // Size: the spread of the same points about their centre, a cue to
    // depth that needs no torso (a farther person is smaller).
    double spread_d = 0, spread_t = 0;
    for (int i = 0; i < kBodyPoints; ++i) {
      if (!use[i]) continue;
      spread_d += std::hypot(detection.u(i) - cu / common, detection.v(i) - cv / common);
      spread_t += std::hypot(track.last.u(i) - tu / common, track.last.v(i) - tv / common);
    }
    if (spread_d > 0 && spread_t > 0) cost += std::abs(std::log(spread_d / spread_t));
  } else {
    const Box a = BodyBox(track.last), b = BodyBox(detection);
    cost = std::hypot(b.centre_u() - (a.centre_u() + du), b.centre_v() - (a.centre_v() + dv)) / scale;
    const double torso = TorsoLength(detection);
    if (torso > 0 && track.torso > 0) cost += std::abs(std::log(torso / track.torso));
  }
  return cost;
}

int Tracker::Start(const Keypoints2D& detection, int detector_id) {
  const int id = static_cast<int>(info_.size());
  TrackInfo info;
  info.id = id;
  info.detector_id = detector_id;
  info.first_frame = info.last_frame = frame_;
  info.observed = 1;
  info_.push_back(info);
  State state;
  state.last = detection;
  state.torso = TorsoLength(detection);
  state_.push_back(state);
  return id;
}

void Tracker::Match(int id, const Keypoints2D& detection) {
  State& s = state_[id];
  TrackInfo& info = info_[id];
  const int gap = frame_ - info.last_frame;
  // The body's displacement: of its torso (neck and midhip) where both
  // frames saw it, since limbs swing faster than the body moves; else the
  // prediction's.
  double mu = s.velocity[0] * gap, mv = s.velocity[1] * gap;
  const bool torso_seen = s.age[keypoints::kNeck] == 0 && s.age[keypoints::kMidHip] == 0 &&
                          s.last.visible(keypoints::kNeck) && s.last.visible(keypoints::kMidHip) &&
                          detection.visible(keypoints::kNeck) && detection.visible(keypoints::kMidHip);
  if (torso_seen && gap > 0) {
    mu = 0.5 * (detection.u(keypoints::kNeck) - s.last.u(keypoints::kNeck) + detection.u(keypoints::kMidHip) -
                s.last.u(keypoints::kMidHip));
    mv = 0.5 * (detection.v(keypoints::kNeck) - s.last.v(keypoints::kNeck) + detection.v(keypoints::kMidHip) -
                s.last.v(keypoints::kMidHip));
    const double keep = s.has_velocity ? 0.5 : 0.0;
    s.velocity[0] = keep * s.velocity[0] + (1 - keep) * mu / gap;
    s.velocity[1] = keep * s.velocity[1] + (1 - keep) * mv / gap;
    s.has_velocity = true;
  }
  // Points hidden now keep their last place, moved with the body, for up
  // to max_gap_frames: a partly occluded person is still compared with its
  // whole figure, not with whatever few points are left.
  for (int i = 0; i < kBodyPoints; ++i) {
    if (detection.visible(i)) {
      s.last.Set(i, detection.u(i), detection.v(i));
      s.age[i] = 0;
    } else if (s.last.visible(i) && (s.age[i] += gap) <= options_.max_gap_frames) {
      s.last.Set(i, static_cast<float>(s.last.u(i) + mu), static_cast<float>(s.last.v(i) + mv));
    } else {
      s.last.Hide(i);
    }
  }
  if (const double torso = TorsoLength(detection); torso > 0) s.torso = torso;
  info.last_frame = frame_;
  ++info.observed;
}

std::vector<int> Tracker::Update(std::span<const Keypoints2D> people, std::span<const int> detector_ids) {
  if (!detector_ids.empty() && detector_ids.size() != people.size()) std::abort();  // documented caller bug
  for (TrackInfo& info : info_) {
    // Unmatched in frames last_frame + 1 .. frame_ - 1.
    if (!info.ended && frame_ - info.last_frame - 1 > options_.max_gap_frames) info.ended = true;
  }
  int seen_before = 0;  // tracks matched in the previous frame
  for (const TrackInfo& info : info_) seen_before += frame_ > 0 && info.last_frame == frame_ - 1;
  const int n = static_cast<int>(people.size());
  std::vector<int> assigned(n, -1);
  std::vector<bool> trackable(n), matched(info_.size(), false);
  for (int d = 0; d < n; ++d) trackable[d] = VisibleBodyPoints(people[d]) >= options_.min_points;

  // 1. Detector identities (a repeated id within the frame counts as none).
  std::vector<int> ids(n, -1);
  std::map<int, int> id_count;
  for (int d = 0; d < n && !detector_ids.empty(); ++d) {
    if (detector_ids[d] >= 0) ++id_count[detector_ids[d]];
  }
  for (int d = 0; d < n && !detector_ids.empty(); ++d) {
    if (trackable[d] && detector_ids[d] >= 0 && id_count[detector_ids[d]] == 1) ids[d] = detector_ids[d];
  }
  for (int d = 0; d < n; ++d) {
    if (ids[d] < 0) continue;
    for (const TrackInfo& info : info_) {
      if (!info.ended && info.detector_id == ids[d]) assigned[d] = info.id;
    }
    if (assigned[d] >= 0) matched[assigned[d]] = true;  // else step 3 starts a track carrying the id
  }

  // 2. The others, by keypoint distance.
  std::vector<int> rows, cols;  // detections and tracks taking part
  for (int d = 0; d < n; ++d) {
    if (trackable[d] && ids[d] < 0) rows.push_back(d);
  }
  for (const TrackInfo& info : info_) {
    if (!info.ended && !matched[info.id]) cols.push_back(info.id);
  }
  Eigen::MatrixXd cost(rows.size(), cols.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    for (size_t c = 0; c < cols.size(); ++c) {
      cost(r, c) = Cost(state_[cols[c]], frame_ - info_[cols[c]].last_frame, people[rows[r]]);
    }
  }
  const std::vector<int> pairs = GatedAssignment(cost, options_.max_cost);
  for (size_t r = 0; r < rows.size(); ++r) {
    if (pairs[r] >= 0) assigned[rows[r]] = cols[pairs[r]];
  }
  for (int d = 0; d < n; ++d) {
    if (assigned[d] >= 0) Match(assigned[d], people[d]);
  }

  // 3. New tracks, in detection order.
  for (int d = 0; d < n; ++d) {
    if (trackable[d] && assigned[d] < 0) assigned[d] = Start(people[d], ids[d]);
  }
  ChooseMain(people, assigned, seen_before);
  ++frame_;
  return assigned;
}

void Tracker::ChooseMain(std::span<const Keypoints2D> people, const std::vector<int>& assigned, int seen_before) {
  if (main_ >= 0 && !info_[main_].ended) {
    // The exception of rule 4: the main performer alone in the previous frame, someone else alone in this one.
    const bool jumped = info_[main_].last_frame == frame_ - 1 && seen_before == 1;
    const int tracked = static_cast<int>(std::count_if(assigned.begin(), assigned.end(), [](int t) { return t >= 0; }));
    if (!(jumped && tracked == 1)) return;
  }
  main_ = -1;
  double best = 0;
  for (size_t d = 0; d < assigned.size(); ++d) {
    if (assigned[d] < 0) continue;
    const double score = MainPersonScore(people[d]);
    if (main_ < 0 || score > best || (score == best && assigned[d] < main_)) {
      main_ = assigned[d];
      best = score;
    }
  }
}

}  // namespace mocapnet
