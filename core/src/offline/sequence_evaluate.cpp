#include "mocapnet/offline/sequence_evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "mocapnet/kinematics.h"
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
  std::vector<Row> truth;
  std::vector<std::optional<Keypoints2D>> seen;
  double fps = 30;
};

double Uniform(std::mt19937_64* rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(*rng); }

// Places the whole clip with one camera (see the header): up to kPlacements
// tries, the first that keeps every frame in the image, else the best.
Clip PlaceClip(const PoseLibrary& library, int poses, const SampleGenerator& gen, std::mt19937_64* rng) {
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
    const Eigen::Vector3d anchor = CameraToWorld(g.camera.BackProject(
        Uniform(rng, 0.0, g.camera.width), Uniform(rng, 0.0, g.camera.height), Uniform(rng, g.depth_min_mm, g.depth_max_mm)));
    Clip clip;
    int seen = 0;
    for (int f = 0; f < poses; ++f) {
      Row row;
      for (int c = 0; c < canonical::kChannelCount; ++c) row[c] = library.poses(f, c);
      const Eigen::Vector3d moved = Eigen::Vector3d(row[position[0]], row[position[1]], row[position[2]]) - mean;
      const Eigen::Vector3d root = anchor + turn * moved;
      for (int k = 0; k < 3; ++k) row[position[k]] = root[k];
      TurnRootAboutVertical(heading, row.data());
      const bool in_image = gen.Render(row.data(), &s, rng, false, false);
      clip.truth.push_back(row);
      clip.seen.push_back(in_image ? std::optional<Keypoints2D>(s.keypoints) : std::nullopt);
      seen += in_image;
    }
    if (seen > best_seen) {
      best = std::move(clip);
      best_seen = seen;
    }
  }
  return best;
}

// The detector's view at one noise level: pixel noise, dropped joints, dropped frames.
std::vector<Keypoints2D> Detect(const Clip& clip, double sigma, const SequenceEvaluationOptions& o, std::mt19937_64* rng) {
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
    std::mt19937_64 placement_rng(o.seed * 0x9E3779B97F4A7C15ull + fi);
    const Clip clip = PlaceClip(*library, poses, gen, &placement_rng);
    const double fps = 1.0 / library->clip_pose_interval[0];
    char line[512];
    std::snprintf(line, sizeof line, "%s: %d frames at %.0f fps", std::filesystem::path(files[fi]).filename().c_str(),
                  poses, fps);
    report.clips.push_back(line);
    for (size_t ni = 0; ni < o.noise_pixels.size(); ++ni) {
      std::mt19937_64 detector_rng(o.seed * 0xD1B54A32D192ED03ull + fi * 7919 + ni);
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
  return json{{"clips", r.clips}, {"temporal", r.temporal}, {"rows", rows}}.dump(2) + "\n";
}

}  // namespace mocapnet
