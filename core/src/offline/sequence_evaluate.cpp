#include "mocapnet/offline/sequence_evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "mocapnet/kinematics.h"
#include "mocapnet/sequence.h"
#include "mocapnet/offline/evaluate.h"

namespace mocapnet {

namespace {

using Joints = Eigen::Matrix<double, 3, kEvalJointCount>;
using Row = std::array<double, canonical::kChannelCount>;

constexpr int kPlacements = 20;
constexpr int kMaxLag = 10;
constexpr int kChunk = 512;  // frames per Estimate call, bounding the workspace
// The last three only with a refiner: hysteresis, refinement, then no filter, causal or offline.
const char* const kSettings[] = {"per frame", "hysteresis", "causal", "offline",
                                 "refine", "refine + causal", "refine + offline"};
constexpr int kSettingCount = 7, kUnrefinedSettings = 4, kReference = 1;  // lag is measured against "hysteresis"

// One clip as a video: the true rows and what the camera saw (nullopt: the
// person left the image).
struct Clip {
  std::vector<Row> truth;  // camera frame
  Motion world;            // with a mount: the truth upright on its floor
  std::vector<std::optional<Keypoints2D>> seen;
  double fps = 30;
};

using offline::Random;

double Uniform(Random* rng, double lo, double hi) { return rng->Uniform(lo, hi); }

// A point of the camera frame seen at a uniform pixel of the image, at a
// uniform depth of the generator's range; drawn x, y, then depth (named, as
// arguments of one call the order would be the compiler's).
Eigen::Vector3d RandomPointInView(const GeneratorOptions& g, Random* rng) {
  const double x = Uniform(rng, 0.0, g.camera.width);
  const double y = Uniform(rng, 0.0, g.camera.height);
  const double depth = Uniform(rng, g.depth_min_mm, g.depth_max_mm);
  return g.camera.BackProject(x, y, depth);
}

// Adds one frame of a clip: the true row and what the camera saw of it
// (nullopt: the person left the image). Returns whether it was seen.
bool AddSeenFrame(const Row& row, const SampleGenerator& gen, Random* rng, Sample* s, Clip* clip) {
  const bool in_image = gen.Render(row.data(), s, rng, false, false);
  clip->truth.push_back(row);
  clip->seen.push_back(in_image ? std::optional<Keypoints2D>(s->keypoints) : std::nullopt);
  return in_image;
}

// Places the whole clip with one camera (see the header): up to kPlacements
// tries, the first that keeps every frame in the image, else the best.
Clip PlaceClip(const PoseLibrary& library, int poses, const SampleGenerator& gen, Random* rng) {
  const Armature& a = CanonicalArmature();
  const int position[3] = {a.FindChannel(0, ChannelType::kXposition), a.FindChannel(0, ChannelType::kYposition),
                           a.FindChannel(0, ChannelType::kZposition)};
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int f = 0; f < poses; ++f) {
    for (int k = 0; k < 3; ++k) mean[k] += library.poses(f, position[k]) / poses;
  }
  const GeneratorOptions& g = gen.options();
  Clip best;
  int best_seen = -1;
  Sample s;
  for (int attempt = 0; attempt < kPlacements && best_seen < poses; ++attempt) {
    const double heading = Uniform(rng, -180.0, 180.0);
    const Eigen::Matrix3d turn = AxisRotation(ChannelType::kYrotation, heading);
    const Eigen::Vector3d anchor = CameraToWorld(RandomPointInView(g, rng));
    Clip clip;
    int seen = 0;
    for (int f = 0; f < poses; ++f) {
      Row row;
      for (int c = 0; c < canonical::kChannelCount; ++c) row[c] = library.poses(f, c);
      const Eigen::Vector3d moved = Eigen::Vector3d(row[position[0]], row[position[1]], row[position[2]]) - mean;
      const Eigen::Vector3d root = anchor + turn * moved;
      for (int k = 0; k < 3; ++k) row[position[k]] = root[k];
      TurnRootAboutVertical(heading, row.data());
      seen += AddSeenFrame(row, gen, rng, &s, &clip);
    }
    if (seen > best_seen) {
      best = std::move(clip);
      best_seen = seen;
    }
  }
  return best;
}

Motion RowsToMotion(const std::vector<Row>& rows, double frame_time) {
  Motion m;
  m.armature = CanonicalArmature();
  m.frame_time = frame_time;
  m.frames.resize(rows.size(), canonical::kChannelCount);
  for (size_t r = 0; r < rows.size(); ++r) {
    for (int c = 0; c < canonical::kChannelCount; ++c) m.frames(r, c) = rows[r][c];
  }
  return m;
}

// Places the whole clip on the floor in front of the mounted camera (see
// the header), the best of 2 * kPlacements tries as PlaceClip.
Clip PlaceOnFloor(const PoseLibrary& library, int poses, const SampleGenerator& gen, const CameraMount& mount,
                  Random* rng) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int f = 0; f < poses; ++f) {
    for (int k = 0; k < 3; ++k) mean[k] += library.poses(f, k) / poses;
  }
  const GeneratorOptions& g = gen.options();
  const Eigen::Matrix3d up = UprightRotation(mount);
  Clip best;
  int best_seen = -1;
  Sample s;
  for (int attempt = 0; attempt < 2 * kPlacements && best_seen < poses; ++attempt) {
    const double heading = Uniform(rng, -180.0, 180.0);
    const Eigen::Matrix3d turn = AxisRotation(ChannelType::kYrotation, heading);
    const Eigen::Vector3d seen_at = CameraToWorld(RandomPointInView(g, rng));
    Eigen::Vector3d anchor = up * seen_at;  // horizontal place in the world; heights are the clip's own
    anchor.y() = 0;
    Clip clip;
    std::vector<Row> world;
    for (int f = 0; f < poses; ++f) {
      Row row;
      for (int c = 0; c < canonical::kChannelCount; ++c) row[c] = library.poses(f, c);
      Eigen::Vector3d moved(row[0] - mean.x(), 0, row[2] - mean.z());
      const Eigen::Vector3d root = anchor + turn * moved + Eigen::Vector3d(0, row[1], 0);
      for (int k = 0; k < 3; ++k) row[k] = root[k];
      TurnRootAboutVertical(heading, row.data());
      world.push_back(row);
    }
    clip.world = RowsToMotion(world, library.clip_pose_interval[0]);
    const Motion seen_motion = ToCameraFrame(clip.world, mount);
    int seen = 0;
    for (int f = 0; f < poses; ++f) {
      Row row;
      for (int c = 0; c < canonical::kChannelCount; ++c) row[c] = seen_motion.frames(f, c);
      seen += AddSeenFrame(row, gen, rng, &s, &clip);
    }
    if (seen > best_seen) {
      best = std::move(clip);
      best_seen = seen;
    }
  }
  return best;
}

// The detector's view at one noise level: pixel noise, dropped joints, dropped frames.
std::vector<Keypoints2D> Detect(const Clip& clip, double sigma, const SequenceEvaluationOptions& o, Random* rng) {
  std::vector<Keypoints2D> frames;
  for (const std::optional<Keypoints2D>& seen : clip.seen) {
    if (!seen || Uniform(rng, 0.0, 1.0) < o.frame_drop_probability) {
      frames.emplace_back();  // nobody: no visible point
      continue;
    }
    Keypoints2D k = AddPixelNoise(*seen, sigma, o.generator.camera, rng);
    ApplyPointMask(o.layout, &k);
    for (int p = 0; p < keypoints::kPointCount; ++p) {
      if (p == keypoints::kNeck || p == keypoints::kMidHip || !k.visible(p)) continue;
      if (Uniform(rng, 0.0, 1.0) < o.joint_drop_probability) k.Hide(p);
    }
    frames.push_back(k);
  }
  return frames;
}

void EstimateAll(const Estimator& estimator, const std::vector<Keypoints2D>& frames, std::span<const int> classes,
                 std::vector<PoseEstimate>* out, Estimator::Workspace* ws) {
  out->resize(frames.size());
  for (size_t first = 0; first < frames.size(); first += kChunk) {
    const size_t n = std::min<size_t>(kChunk, frames.size() - first);
    estimator.Estimate({frames.data() + first, n}, {out->data() + first, n}, ws,
                       classes.empty() ? classes : classes.subspan(first, n));
  }
}

// The settings' outputs for one noisy clip (the refined ones only with a refiner).
Result<std::array<std::vector<PoseEstimate>, kSettingCount>> RunSettings(const Estimator& estimator,
                                                                          const std::vector<Keypoints2D>& frames,
                                                                          double fps, const SequenceEvaluationOptions& o,
                                                                          Estimator::Workspace* ws) {
  const TemporalOptions& temporal = o.temporal;
  std::array<std::vector<PoseEstimate>, kSettingCount> out;
  TemporalOptions per_frame = temporal, hysteresis = temporal, causal = temporal;
  per_frame.filter = hysteresis.filter = FilterMode::kOff;
  per_frame.hysteresis_degrees = 0;
  per_frame.hysteresis_frames = 1;
  causal.filter = FilterMode::kCausal;
  Result<SequenceFilter> hold = SequenceFilter::Create(per_frame, fps, estimator.model());
  Result<SequenceFilter> classes_filter = SequenceFilter::Create(hysteresis, fps, estimator.model());
  Result<SequenceFilter> causal_filter = SequenceFilter::Create(causal, fps, estimator.model());
  for (const Status& s : {hold.status(), classes_filter.status(), causal_filter.status()}) MOCAPNET_RETURN_IF_ERROR(s);

  EstimateAll(estimator, frames, {}, &out[0], ws);
  hold->Filter(out[0]);

  std::vector<Estimator::Heading> headings(frames.size());
  for (size_t first = 0; first < frames.size(); first += kChunk) {
    const size_t n = std::min<size_t>(kChunk, frames.size() - first);
    estimator.EstimateHeadings({frames.data() + first, n}, {headings.data() + first, n}, ws);
  }
  std::vector<int> classes(frames.size());
  classes_filter->ChooseClasses(headings, classes);
  EstimateAll(estimator, frames, classes, &out[1], ws);
  out[2] = out[1];
  out[3] = out[1];
  if (o.refiner) {
    out[4] = out[1];
    RefineSequenceState state;
    o.refiner->RefineSequence(frames, o.generator.camera, out[4], &state);
    out[5] = out[4];
    out[6] = out[4];
    Result<SequenceFilter> refined_hold = SequenceFilter::Create(hysteresis, fps, estimator.model());
    Result<SequenceFilter> refined_causal = SequenceFilter::Create(causal, fps, estimator.model());
    for (const Status& s : {refined_hold.status(), refined_causal.status()}) MOCAPNET_RETURN_IF_ERROR(s);
    refined_hold->Filter(out[4]);
    refined_causal->Filter(out[5]);
    SmoothOffline(temporal, fps, out[6]);
  }
  classes_filter->Filter(out[1]);
  causal_filter->Filter(out[2]);
  SmoothOffline(temporal, fps, out[3]);
  return out;
}

// Sums of one setting at one noise level.
struct Tally {
  int frames = 0, not_estimated = 0, flips = 0, side_right = 0;
  double pa = 0, jitter = 0, truth_jitter = 0, root_error = 0, root_jitter = 0;
  int jitter_terms = 0;
  std::array<double, 2 * kMaxLag + 1> lag_sq{};
  std::array<double, 2 * kMaxLag + 1> lag_n{};
};

Joints HipRelative(const Joints& j) { return j.colwise() - j.col(0); }

// Mean over the non-hip joints of |a - 2b + c|.
double SecondDifference(const Joints& a, const Joints& b, const Joints& c) {
  return (a - 2 * b + c).rightCols<kEvalJointCount - 1>().colwise().norm().mean();
}

void ScoreClip(const Clip& clip, const std::vector<PoseEstimate>& out, const std::vector<Joints>& reference, int first,
               int classes, Tally* t, std::vector<Joints>* relative) {
  const int n = static_cast<int>(out.size());
  const int ry = CanonicalArmature().FindChannel(0, ChannelType::kYrotation);
  std::vector<Joints> truth_relative;
  std::vector<Eigen::Vector3d> root;
  relative->clear();
  int previous_side = -1, previous_truth = -1;
  for (int f = first; f < n; ++f) {
    const Joints truth = EvalJointPositions(clip.truth[f].data());
    const Joints predicted = EvalJointPositions(out[f].channels.data());
    ++t->frames;
    t->not_estimated += out[f].result != FrameResult::kOk;
    t->pa += ProcrustesError(predicted, truth).mean;
    t->root_error += (predicted.col(0) - truth.col(0)).norm();
    root.push_back(predicted.col(0));
    relative->push_back(HipRelative(predicted));
    truth_relative.push_back(HipRelative(truth));
    const int side = out[f].class_index >= 0 ? out[f].class_index : previous_side;
    const int truth_side = SectorOf(clip.truth[f][ry], classes);
    if (previous_side >= 0 && side != previous_side && truth_side == previous_truth) ++t->flips;
    t->side_right += side == truth_side;
    previous_side = side;
    previous_truth = truth_side;
  }
  const std::vector<Joints>& r = *relative;
  for (size_t k = 1; k + 1 < r.size(); ++k) {
    t->jitter += SecondDifference(r[k + 1], r[k], r[k - 1]);
    t->truth_jitter += SecondDifference(truth_relative[k + 1], truth_relative[k], truth_relative[k - 1]);
    t->root_jitter += (root[k + 1] - 2 * root[k] + root[k - 1]).norm();
    ++t->jitter_terms;
  }
  if (reference.empty()) return;
  for (int lag = -kMaxLag; lag <= kMaxLag; ++lag) {
    for (int k = std::max(0, lag); k < static_cast<int>(r.size()) && k - lag < static_cast<int>(reference.size()); ++k) {
      t->lag_sq[lag + kMaxLag] += (r[k] - reference[k - lag]).squaredNorm();
      t->lag_n[lag + kMaxLag] += 1;
    }
  }
}

double BestLag(const Tally& t) {
  std::array<double, 2 * kMaxLag + 1> mse;
  int best = 0;
  for (int i = 0; i < 2 * kMaxLag + 1; ++i) {
    mse[i] = t.lag_n[i] > 0 ? t.lag_sq[i] / t.lag_n[i] : 1e300;
    if (mse[i] < mse[best]) best = i;
  }
  double offset = 0;
  if (best > 0 && best < 2 * kMaxLag) {  // the parabola through the minimum and its neighbours
    const double a = mse[best - 1], b = mse[best], c = mse[best + 1];
    const double curvature = a - 2 * b + c;
    if (curvature > 0) offset = 0.5 * (a - c) / curvature;
  }
  return best - kMaxLag + offset;
}

// Sums of the floor scores at one noise level.
struct FloorTally {
  int frames = 0, clips = 0, contact_frames = 0, slide_terms = 0, truth_slide_terms = 0;
  double ankle_median = 0, truth_median = 0, ankle_spread = 0, truth_spread = 0, lean = 0, truth_lean = 0;
  double contact_height = 0, sliding = 0, truth_sliding = 0, tilt = 0, height_error = 0;
};

struct BodyTrack {
  std::vector<double> lower_ankle, lean;
  std::vector<Eigen::Vector3d> ankle[2];
};

BodyTrack TrackBody(const Motion& m, int first) {
  const Armature& a = m.armature;
  const int hip = a.FindJoint("hip"), neck = a.FindJoint("neck"), ankle[2] = {a.FindJoint("lFoot"), a.FindJoint("rFoot")};
  BodyTrack b;
  JointTransforms t;
  for (int r = first; r < m.frame_count(); ++r) {
    ForwardKinematics(a, m.frames.row(r).data(), &t);
    b.lower_ankle.push_back(std::min(t.positions[ankle[0]].y(), t.positions[ankle[1]].y()));
    const Eigen::Vector3d spine = (t.positions[neck] - t.positions[hip]).normalized();
    b.lean.push_back(std::acos(std::clamp(spine.y(), -1.0, 1.0)) * 180.0 / M_PI);
    for (int k = 0; k < 2; ++k) b.ankle[k].push_back(t.positions[ankle[k]]);
  }
  return b;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}
double Spread(const std::vector<double>& v) {
  if (v.empty()) return 0;
  double mean = 0, sq = 0;
  for (double x : v) mean += x / v.size();
  for (double x : v) sq += (x - mean) * (x - mean) / v.size();
  return std::sqrt(sq);
}
double Mean(const std::vector<double>& v) {
  double sum = 0;
  for (double x : v) sum += x;
  return v.empty() ? 0 : sum / v.size();
}

// The floor scores of one clip's output (see the header), from its first estimated frame on.
void ScoreFloor(const Clip& clip, const std::vector<PoseEstimate>& out, double fps, const CameraMount& mount,
                bool floor_on, int first, FloorTally* t) {
  MotionAssembler assembler(1.0 / fps);
  for (size_t f = 0; f < out.size(); ++f) assembler.AddEstimate(out[f], !clip.seen[f].has_value());
  Motion motion = assembler.Finish();
  FloorEstimate estimate;  // off: the camera's own frame, Y up at the camera's height 0
  if (floor_on) motion = StandOnFloor(motion, fps, &estimate);
  motion.frames = motion.frames.bottomRows(motion.frame_count() - 1).eval();  // without the T-pose
  const BodyTrack o = TrackBody(motion, first), w = TrackBody(clip.world, first);
  const Eigen::Vector3d true_up = UprightRotation(mount).transpose() * Eigen::Vector3d::UnitY();
  const int n = static_cast<int>(o.lean.size());
  t->frames += n;
  ++t->clips;
  t->ankle_median += Median(o.lower_ankle);
  t->truth_median += Median(w.lower_ankle);
  t->ankle_spread += Spread(o.lower_ankle);
  t->truth_spread += Spread(w.lower_ankle);
  t->lean += Mean(o.lean);
  t->truth_lean += Mean(w.lean);
  t->tilt += std::acos(std::clamp(estimate.up.normalized().dot(true_up), -1.0, 1.0)) * 180.0 / M_PI;
  t->height_error += std::fabs(estimate.mount.height_mm - mount.height_mm);
  std::vector<double> soles;
  // The truth's contacts, on its own floor level (the lowest tenth of its sole heights).
  const FootTrack truth_feet = TrackFeet(clip.world, Eigen::Vector3d::UnitY(), 0.0, fps);
  for (const auto& h : truth_feet.height_mm) soles.push_back(std::min(h[0], h[1]));
  std::vector<double> sorted = soles;
  std::sort(sorted.begin(), sorted.end());
  const double level = sorted.empty() ? 0.0 : sorted[sorted.size() / 10];
  const std::vector<std::array<bool, 2>> contacts =
      DetectContacts(TrackFeet(clip.world, Eigen::Vector3d::UnitY(), level, fps));
  const auto horizontal = [](const Eigen::Vector3d& d) { return std::hypot(d.x(), d.z()); };
  for (int k = 0; k < n; ++k) {
    for (int foot = 0; foot < 2; ++foot) {
      const int f = first + k;
      if (!contacts[f][foot]) continue;
      ++t->contact_frames;
      t->contact_height += std::fabs(o.ankle[foot][k].y() - w.ankle[foot][k].y());
      if (k == 0 || !contacts[f - 1][foot]) continue;
      t->sliding += horizontal(o.ankle[foot][k] - o.ankle[foot][k - 1]);
      t->truth_sliding += horizontal(w.ankle[foot][k] - w.ankle[foot][k - 1]);
      ++t->slide_terms;
    }
  }
}

}  // namespace

Result<SequenceReport> RunSequenceEvaluation(const Estimator& estimator, const std::vector<std::string>& files,
                                             const SequenceEvaluationOptions& o) {
  if (files.empty()) return Status::InvalidArgument("no files to evaluate");
  if (o.noise_pixels.empty()) return Status::InvalidArgument("no noise levels");
  MOCAPNET_RETURN_IF_ERROR(ValidateTemporalOptions(o.temporal));
  SequenceReport report;
  report.temporal = DescribeTemporalOptions(o.temporal);
  const int classes = static_cast<int>(estimator.model().classes().size());
  std::vector<Tally> tallies(kSettingCount * o.noise_pixels.size());
  const int settings = o.refiner ? kSettingCount : kUnrefinedSettings;
  Estimator::Workspace ws;
  if (o.floor && !o.mount) return Status::InvalidArgument("a floor evaluation needs a camera mount");
  if (o.mount) {
    MOCAPNET_RETURN_IF_ERROR(ValidateCameraMount(*o.mount));
    char text[160];
    std::snprintf(text, sizeof text, "pitch %g deg, roll %g deg, height %g mm", o.mount->pitch_degrees,
                  o.mount->roll_degrees, o.mount->height_mm);
    report.mount = text;
  }
  std::vector<FloorTally> floor_tallies(o.noise_pixels.size());
  for (size_t fi = 0; fi < files.size(); ++fi) {
    LibraryOptions lo;
    lo.stride = o.stride;
    Result<PoseLibrary> library = LoadPoseLibrary({files[fi]}, lo);
    if (!library.ok()) return library.status();
    const int poses = o.limit_frames > 0 ? std::min(o.limit_frames, library->pose_count()) : library->pose_count();
    GeneratorOptions g = o.generator;
    g.max_noise_pixels = 0;
    g.drop_probability = 0;
    const SampleGenerator gen(&*library, g, ClassA(), 0);
    Random placement_rng = Random::FromSeed(o.seed * 0x9E3779B97F4A7C15ull + fi);
    const Clip clip = o.mount ? PlaceOnFloor(*library, poses, gen, *o.mount, &placement_rng)
                              : PlaceClip(*library, poses, gen, &placement_rng);
    const double fps = 1.0 / library->clip_pose_interval[0];
    char line[512];
    std::snprintf(line, sizeof line, "%s: %d frames at %.0f fps", std::filesystem::path(files[fi]).filename().c_str(),
                  poses, fps);
    report.clips.push_back(line);
    for (size_t ni = 0; ni < o.noise_pixels.size(); ++ni) {
      Random detector_rng = Random::FromSeed(o.seed * 0xD1B54A32D192ED03ull + fi * 7919 + ni);
      const std::vector<Keypoints2D> frames = Detect(clip, o.noise_pixels[ni], o, &detector_rng);
      Result<std::array<std::vector<PoseEstimate>, kSettingCount>> out =
          RunSettings(estimator, frames, fps, o, &ws);
      if (!out.ok()) return out.status();
      int first = 0;
      while (first < poses && (*out)[0][first].result != FrameResult::kOk) ++first;
      if (first == poses) continue;  // nothing estimated in this clip at this noise
      std::vector<Joints> reference, relative;
      ScoreClip(clip, (*out)[kReference], {}, first, classes, &tallies[ni * kSettingCount + kReference], &reference);
      for (int s = 0; s < settings; ++s) {
        if (s == kReference) continue;
        ScoreClip(clip, (*out)[s], reference, first, classes, &tallies[ni * kSettingCount + s], &relative);
      }
      if (o.floor) ScoreFloor(clip, (*out)[settings - 1], fps, *o.mount, *o.floor, first, &floor_tallies[ni]);
    }
  }
  for (size_t ni = 0; ni < o.noise_pixels.size(); ++ni) {
    for (int s = 0; s < settings; ++s) {
      const Tally& t = tallies[ni * kSettingCount + s];
      SequenceScores r;
      r.setting = kSettings[s];
      r.noise = o.noise_pixels[ni];
      r.frames = t.frames;
      r.not_estimated = t.not_estimated;
      r.mpjpe_pa = t.pa / std::max(1, t.frames);
      r.jitter = t.jitter / std::max(1, t.jitter_terms);
      r.truth_jitter = t.truth_jitter / std::max(1, t.jitter_terms);
      r.root_error = t.root_error / std::max(1, t.frames);
      r.root_jitter = t.root_jitter / std::max(1, t.jitter_terms);
      r.flips = t.flips;
      r.class_right = static_cast<double>(t.side_right) / std::max(1, t.frames);
      r.lag_frames = s == kReference ? 0.0 : BestLag(t);
      report.rows.push_back(r);
    }
  }
  for (size_t ni = 0; o.floor && ni < o.noise_pixels.size(); ++ni) {
    const FloorTally& t = floor_tallies[ni];
    const double clips = std::max(1, t.clips);
    FloorScores f;
    f.setting = std::string(kSettings[settings - 1]) + (*o.floor ? " + floor on" : " + floor off");
    f.noise = o.noise_pixels[ni];
    f.frames = t.frames;
    f.ankle_median = t.ankle_median / clips;
    f.truth_ankle_median = t.truth_median / clips;
    f.ankle_spread = t.ankle_spread / clips;
    f.truth_ankle_spread = t.truth_spread / clips;
    f.lean = t.lean / clips;
    f.truth_lean = t.truth_lean / clips;
    f.contact_frames = t.contact_frames;
    f.contact_height_error = t.contact_height / std::max(1, t.contact_frames);
    f.sliding = t.sliding / std::max(1, t.slide_terms);
    f.truth_sliding = t.truth_sliding / std::max(1, t.slide_terms);
    f.floor_tilt = t.tilt / clips;
    f.floor_height_error = t.height_error / clips;
    report.floor.push_back(f);
  }
  return report;
}

std::string FormatSequenceMarkdown(const SequenceReport& r) {
  std::string out = "Clips:\n\n";
  for (const std::string& c : r.clips) out += "- " + c + "\n";
  out += "\nTemporal settings: `" + r.temporal + "`\n\n";
  out += "| setting | noise σ (px) | frames | not estimated | MPJPE-PA (mm) | jitter (mm/frame²) | truth jitter (mm/frame²) "
         "| root error (mm) | root jitter (mm/frame²) | front/back flips | class side right | lag (frames) |\n"
         "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const SequenceScores& s : r.rows) {
    char line[320];
    std::snprintf(line, sizeof line, "| %s | %g | %d | %d | %.1f | %.2f | %.2f | %.0f | %.2f | %d | %.1f%% | %.2f |\n",
                  s.setting.c_str(), s.noise, s.frames, s.not_estimated, s.mpjpe_pa, s.jitter, s.truth_jitter,
                  s.root_error, s.root_jitter, s.flips, 100.0 * s.class_right, s.lag_frames);
    out += line;
  }
  if (!r.mount.empty()) out += "\nCamera: " + r.mount + "\n";
  if (!r.floor.empty()) {
    out += "\n| setting | noise σ (px) | frames | lower ankle median (mm) | truth | lower ankle spread (mm) | truth "
           "| mean lean (°) | truth | contact foot-frames | contact height error (mm) | sliding (mm/frame) | truth "
           "| floor tilt (°) | floor height error (mm) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const FloorScores& f : r.floor) {
      char line[400];
      std::snprintf(line, sizeof line,
                    "| %s | %g | %d | %.0f | %.0f | %.0f | %.0f | %.1f | %.1f | %d | %.0f | %.1f | %.1f | %.1f | %.0f |\n",
                    f.setting.c_str(), f.noise, f.frames, f.ankle_median, f.truth_ankle_median, f.ankle_spread,
                    f.truth_ankle_spread, f.lean, f.truth_lean, f.contact_frames, f.contact_height_error, f.sliding,
                    f.truth_sliding, f.floor_tilt, f.floor_height_error);
      out += line;
    }
  }
  return out;
}

std::string FormatSequenceJson(const SequenceReport& r) {
  using nlohmann::json;
  json rows = json::array();
  for (const SequenceScores& s : r.rows) {
    rows.push_back({{"setting", s.setting}, {"noise_px", s.noise}, {"frames", s.frames},
                    {"not_estimated", s.not_estimated}, {"mpjpe_pa_mm", s.mpjpe_pa}, {"jitter_mm_per_frame2", s.jitter},
                    {"truth_jitter_mm_per_frame2", s.truth_jitter}, {"root_error_mm", s.root_error},
                    {"root_jitter_mm_per_frame2", s.root_jitter}, {"flips", s.flips},
                    {"class_side_right", s.class_right}, {"lag_frames", s.lag_frames}});
  }
  json floor = json::array();
  for (const FloorScores& f : r.floor) {
    floor.push_back({{"setting", f.setting}, {"noise_px", f.noise}, {"frames", f.frames},
                     {"lower_ankle_median_mm", f.ankle_median}, {"truth_lower_ankle_median_mm", f.truth_ankle_median},
                     {"lower_ankle_spread_mm", f.ankle_spread}, {"truth_lower_ankle_spread_mm", f.truth_ankle_spread},
                     {"mean_lean_degrees", f.lean}, {"truth_mean_lean_degrees", f.truth_lean},
                     {"contact_foot_frames", f.contact_frames}, {"contact_height_error_mm", f.contact_height_error},
                     {"sliding_mm_per_frame", f.sliding}, {"truth_sliding_mm_per_frame", f.truth_sliding},
                     {"floor_tilt_degrees", f.floor_tilt}, {"floor_height_error_mm", f.floor_height_error}});
  }
  return json{{"clips", r.clips}, {"temporal", r.temporal}, {"rows", rows}, {"mount", r.mount}, {"floor", floor}}.dump(2) +
         "\n";
}

}  // namespace mocapnet
