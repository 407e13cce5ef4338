#include "mocapnet/offline/scenes.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>

#include "mocapnet/multi_person.h"
#include "mocapnet/offline/evaluate.h"

namespace mocapnet {

namespace {

using K = keypoints::Body;
constexpr double kHipAboveCentreMm = 200;  // keeps raised hands and feet in frame alike
constexpr int kMinReportedPoints = 5;      // a detector reports nobody with less

// Where performer p's hips are at frame f: image x as a share of the width, depth.
struct Place {
  double x_share, depth_mm;
};

Place PathOf(SceneLayout layout, int p, int people, int f, int frames) {
  const double t = frames > 1 ? static_cast<double>(f) / (frames - 1) : 0;
  if (layout == SceneLayout::kApart) return {people == 1 ? 0.5 : 0.2 + 0.6 * p / (people - 1), 4500};
  if (p == 0) return {0.2 + 0.6 * t, 4500};
  if (p == 1) return {0.8 - 0.6 * t, 6000};
  return {0.5, 7500};
}

// Sideways sway of the performers that do not walk: one cycle per 3 s at 30 fps.
double SwayMm(SceneLayout layout, int p, int f) {
  return layout == SceneLayout::kCrossing && p < 2 ? 0 : 100 * std::sin(2 * M_PI * f / 90.0 + p);
}

// Ping-pong through a clip's poses so a scene longer than the clip never jumps.
int PoseAt(const PoseLibrary& library, int clip, int f) {
  const int first = library.clip_first_pose[clip];
  const int end = clip + 1 < static_cast<int>(library.clip_first_pose.size()) ? library.clip_first_pose[clip + 1]
                                                                                  : library.pose_count();
  const int length = end - first;
  if (length <= 1) return first;
  const int period = 2 * (length - 1), k = f % period;
  return first + (k < length ? k : period - k);
}

double SegmentDistance(double pu, double pv, double au, double av, double bu, double bv) {
  const double du = bu - au, dv = bv - av, length2 = du * du + dv * dv;
  const double t = length2 > 0 ? std::clamp(((pu - au) * du + (pv - av) * dv) / length2, 0.0, 1.0) : 0.0;
  return std::hypot(pu - (au + t * du), pv - (av + t * dv));
}

// The silhouette of a performer: its bones with a radius in mm.
struct Bone {
  int a, b;
  double radius_mm;
};
constexpr Bone kSilhouette[] = {
    {K::kNeck, K::kMidHip, 200},     {K::kNose, K::kNose, 120},       {K::kNeck, K::kRShoulder, 70},
    {K::kRShoulder, K::kRElbow, 70}, {K::kRElbow, K::kRWrist, 70},    {K::kNeck, K::kLShoulder, 70},
    {K::kLShoulder, K::kLElbow, 70}, {K::kLElbow, K::kLWrist, 70},    {K::kMidHip, K::kRHip, 70},
    {K::kRHip, K::kRKnee, 70},       {K::kRKnee, K::kRAnkle, 70},     {K::kMidHip, K::kLHip, 70},
    {K::kLHip, K::kLKnee, 70},       {K::kLKnee, K::kLAnkle, 70},
};

bool InSilhouette(double u, double v, const Keypoints2D& full, double depth_mm) {
  for (const Bone& bone : kSilhouette) {
    const double d = SegmentDistance(u, v, full.u(bone.a), full.v(bone.a), full.u(bone.b), full.v(bone.b));
    if (d < bone.radius_mm / depth_mm) return true;
  }
  return false;
}

int VisibleBody(const Keypoints2D& k) {
  int n = 0;
  for (int p = 0; p < keypoints::kBodyPoints; ++p) n += k.visible(p);
  return n;
}

}  // namespace

const char* SceneLayoutName(SceneLayout layout) { return layout == SceneLayout::kApart ? "apart" : "crossing"; }

Result<Scene> RenderScene(const PoseLibrary& library, const std::vector<int>& clips, const SceneOptions& options) {
  const int people = static_cast<int>(clips.size());
  if (people < 1 || people > kMaxScenePeople) {
    return Status::InvalidArgument("a scene has 1 to " + std::to_string(kMaxScenePeople) + " performers, got " +
                                   std::to_string(people));
  }
  for (int c : clips) {
    if (c < 0 || c >= static_cast<int>(library.clip_first_pose.size())) {
      return Status::InvalidArgument("scene clip " + std::to_string(c) + " is not in the library");
    }
  }
  if (options.frames < 1) return Status::InvalidArgument("a scene needs at least one frame");
  GeneratorOptions with_occlusion;
  with_occlusion.camera = options.camera;
  GeneratorOptions full = with_occlusion;
  full.occlusion.enabled = false;
  const SampleGenerator render(&library, with_occlusion, ClassA(), 0), outline(&library, full, ClassA(), 0);
  const Camera& camera = options.camera;
  offline::Random rng = offline::Random::FromSeed(options.seed);
  std::vector<double> headings(people);
  for (double& h : headings) h = rng.Uniform(-180, 180);

  Scene scene;
  scene.camera = camera;
  scene.unoccluded.resize(people);
  for (int c : clips) {
    (void)c;
    scene.truth.emplace_back(MotionMatrix::Zero(options.frames, canonical::kChannelCount));
  }
  for (int f = 0; f < options.frames; ++f) {
    std::vector<Keypoints2D> seen(people), silhouette(people);
    std::vector<double> depth(people);
    std::vector<bool> in_view(people, false);
    for (int p = 0; p < people; ++p) {
      const int pose = PoseAt(library, clips[p], f);
      const int first = library.clip_first_pose[clips[p]];
      std::array<double, canonical::kChannelCount> row;
      for (int c = 0; c < canonical::kChannelCount; ++c) row[c] = library.poses(pose, c);
      const Place place = PathOf(options.layout, p, people, f, options.frames);
      depth[p] = place.depth_mm;
      const double u = (place.x_share * camera.width - camera.cx) / camera.fx;
      Eigen::Vector3d root = CameraToWorld({u * place.depth_mm + SwayMm(options.layout, p, f), 0, place.depth_mm});
      root.y() = kHipAboveCentreMm + library.poses(pose, 1) - library.poses(first, 1);
      for (int c = 0; c < 3; ++c) row[c] = root[c];
      TurnRootAboutVertical(headings[p], row.data());
      for (int c = 0; c < canonical::kChannelCount; ++c) scene.truth[p](f, c) = row[c];
      Sample s, o;
      if (!render.Render(row.data(), &s, &rng, false, false) || !outline.Render(row.data(), &o, &rng, false, false)) {
        continue;  // partly out of the image: not reported, occluded or not
      }
      seen[p] = AddPixelNoise(s.keypoints, options.noise_pixels, camera, &rng);
      silhouette[p] = o.keypoints;
      in_view[p] = true;
    }
    KeypointFrame frame;
    frame.frame_number = f;
    std::vector<int> who;
    for (int p = 0; p < people; ++p) {
      KeypointFrame clean;
      clean.frame_number = f;
      if (in_view[p]) {
        DetectedPerson d = ToBody25(seen[p], camera);
        d.detector_id = options.detector_ids ? 100 + p : -1;
        clean.people.push_back(d);
      }
      scene.unoccluded[p].push_back(clean);
      if (!in_view[p]) continue;
      Keypoints2D k = seen[p];
      for (int q = 0; q < people && options.occlusion; ++q) {
        if (q == p || !in_view[q] || depth[q] >= depth[p]) continue;
        for (int i = 0; i < keypoints::kPointCount; ++i) {
          if (k.visible(i) && InSilhouette(k.u(i), k.v(i), silhouette[q], depth[q])) k.Hide(i);
        }
      }
      if (VisibleBody(k) < kMinReportedPoints) continue;
      DetectedPerson d = ToBody25(k, camera);
      d.detector_id = options.detector_ids ? 100 + p : -1;
      frame.people.push_back(d);
      who.push_back(p);
    }
    if (options.shuffle) {
      std::vector<int> order(who.size());
      std::iota(order.begin(), order.end(), 0);
      offline::Shuffle(&order, &rng);
      KeypointFrame shuffled;
      shuffled.frame_number = f;
      std::vector<int> shuffled_who;
      for (int i : order) {
        shuffled.people.push_back(frame.people[i]);
        shuffled_who.push_back(who[i]);
      }
      frame = std::move(shuffled);
      who = std::move(shuffled_who);
    }
    scene.frames.push_back(std::move(frame));
    scene.performer.push_back(std::move(who));
  }
  return scene;
}

namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

double FrameError(const Motion& motion, int row, const MotionMatrix& truth, int f) {
  return ProcrustesError(EvalJointPositions(motion.frames.row(row).data()), EvalJointPositions(truth.row(f).data())).mean;
}

// `mocapnet convert` of frames showing one person (--people main).
Result<Motion> ConvertAlone(const Estimator& estimator, const std::vector<KeypointFrame>& frames, const Camera& camera,
                            const TemporalOptions& temporal, const TrackerOptions& tracker, double fps) {
  Result<TrackedSequence> tracked = TrackSequence(frames, camera, keypoints::kDefaultConfidenceThreshold, tracker, "alone");
  if (!tracked.ok()) return tracked.status();
  const PersonFrames& main = tracked->main_frames;
  Result<std::vector<SequenceMotion>> motion = EstimateSequences(estimator, temporal, fps, {&main, 1});
  if (!motion.ok()) return motion.status();
  return motion->front().Finish();
}

}  // namespace

Result<SceneScores> EvaluateScene(const Estimator& estimator, const Scene& scene, const TemporalOptions& temporal,
                                  const TrackerOptions& tracker, double fps) {
  const Camera& camera = scene.camera;
  const int people = static_cast<int>(scene.unoccluded.size());
  SceneScores out;
  out.performers.resize(people);

  // The scene, every tracked person (--people all) and the main output (--people main).
  auto start = std::chrono::steady_clock::now();
  Result<TrackedSequence> tracked =
      TrackSequence(scene.frames, camera, keypoints::kDefaultConfidenceThreshold, tracker, "scene");
  if (!tracked.ok()) return tracked.status();
  std::vector<PersonFrames> inputs;
  for (int id : tracked->people) inputs.push_back(std::move(tracked->track_frames[id]));
  Result<std::vector<SequenceMotion>> motions = EstimateSequences(estimator, temporal, fps, inputs);
  if (!motions.ok()) return motions.status();
  std::vector<Motion> finished;
  for (const SequenceMotion& m : *motions) finished.push_back(m.Finish());
  const double scene_seconds = Seconds(start);
  int detections = 0;
  for (const auto& frame : scene.frames) detections += static_cast<int>(frame.people.size());
  out.person_frames_per_second = detections / std::max(1e-9, scene_seconds);

  // Switches, and which confirmed track holds most of each performer.
  std::vector<std::map<int, int>> held(people);
  std::vector<int> last_track(people, -1);
  int last_main = -1, last_selected = -1;
  for (size_t f = 0; f < scene.frames.size(); ++f) {
    for (size_t d = 0; d < scene.performer[f].size(); ++d) {
      const int p = scene.performer[f][d], track = tracked->track[f][d];
      ++out.performers[p].detected;
      if (track < 0) continue;
      if (last_track[p] >= 0 && track != last_track[p]) ++out.performers[p].switches;
      last_track[p] = track;
      ++held[p][track];
    }
    if (const int chosen = SelectMainPerson(scene.frames[f]); chosen >= 0) {
      const int p = scene.performer[f][chosen];
      if (last_selected >= 0 && p != last_selected) ++out.per_frame_switches;
      last_selected = p;
    }
    if (tracked->main[f] >= 0) {
      const int p = scene.performer[f][tracked->main[f]];
      if (last_main >= 0 && p != last_main) ++out.main_switches;
      last_main = p;
      ++out.main_frames;
    }
  }

  double alone_seconds = 0;
  int alone_frames = 0;
  for (int p = 0; p < people; ++p) {
    PerformerScores& score = out.performers[p];
    // The performer's own detections of the scene, and its unoccluded renders.
    std::vector<KeypointFrame> own(scene.frames.size());
    for (size_t f = 0; f < scene.frames.size(); ++f) {
      own[f].frame_number = scene.frames[f].frame_number;
      for (size_t d = 0; d < scene.performer[f].size(); ++d) {
        if (scene.performer[f][d] == p) own[f].people.push_back(scene.frames[f].people[d]);
      }
    }
    start = std::chrono::steady_clock::now();
    Result<Motion> alone = ConvertAlone(estimator, own, camera, temporal, tracker, fps);
    if (!alone.ok()) return alone.status();
    alone_seconds += Seconds(start);
    alone_frames += score.detected;
    Result<Motion> unoccluded = ConvertAlone(estimator, scene.unoccluded[p], camera, temporal, tracker, fps);
    if (!unoccluded.ok()) return unoccluded.status();

    int best = -1, most = 0;
    for (const auto& [track, count] : held[p]) {
      const auto it = std::find(tracked->people.begin(), tracked->people.end(), track);
      if (it != tracked->people.end() && count > most) {
        best = static_cast<int>(it - tracked->people.begin());
        most = count;
      }
    }
    double sum = 0, alone_sum = 0, unoccluded_sum = 0;
    int scored = 0;
    for (size_t f = 0; f < scene.frames.size(); ++f) {
      if (own[f].people.empty()) continue;
      const TrackInfo* info = best >= 0 ? &tracked->tracks[tracked->people[best]] : nullptr;
      if (!info || static_cast<int>(f) < info->first_frame || static_cast<int>(f) > info->last_frame) {
        ++score.uncovered;
        continue;
      }
      const int frame = static_cast<int>(f);
      sum += FrameError(finished[best], 1 + frame - info->first_frame, scene.truth[p], frame);
      alone_sum += FrameError(*alone, 1 + frame, scene.truth[p], frame);
      unoccluded_sum += FrameError(*unoccluded, 1 + frame, scene.truth[p], frame);
      ++scored;
    }
    score.mpjpe_pa = scored ? sum / scored : 0;
    score.alone_mpjpe_pa = scored ? alone_sum / scored : 0;
    score.unoccluded_mpjpe_pa = scored ? unoccluded_sum / scored : 0;
  }
  out.alone_frames_per_second = alone_frames / std::max(1e-9, alone_seconds);
  return out;
}

std::string FormatSceneMarkdown(const std::vector<SceneScores>& scores) {
  std::string out =
      "| scene | performer | detected | identity switches | uncovered | MPJPE-PA tracked (mm) | MPJPE-PA alone (mm) "
      "| ratio | MPJPE-PA unoccluded (mm) | main switches | per-frame choice switches | person-frames/s tracked "
      "| frames/s alone |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  char line[512];
  for (const SceneScores& s : scores) {
    for (size_t p = 0; p < s.performers.size(); ++p) {
      const PerformerScores& e = s.performers[p];
      std::snprintf(line, sizeof line, "| %s | %zu | %d | %d | %d | %.1f | %.1f | %.3f | %.1f | %s | %s | %s | %s |\n",
                    p == 0 ? s.name.c_str() : "", p, e.detected, e.switches, e.uncovered, e.mpjpe_pa,
                    e.alone_mpjpe_pa, e.alone_mpjpe_pa > 0 ? e.mpjpe_pa / e.alone_mpjpe_pa : 0.0,
                    e.unoccluded_mpjpe_pa,
                    p == 0 ? std::to_string(s.main_switches).c_str() : "",
                    p == 0 ? std::to_string(s.per_frame_switches).c_str() : "",
                    p == 0 ? std::to_string(static_cast<int>(s.person_frames_per_second)).c_str() : "",
                    p == 0 ? std::to_string(static_cast<int>(s.alone_frames_per_second)).c_str() : "");
      out += line;
    }
  }
  return out;
}

}  // namespace mocapnet
