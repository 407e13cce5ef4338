#include "mocapnet/offline/evaluate.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>

#include "mocapnet/armature.h"
#include "mocapnet/nsdm.h"

namespace mocapnet {

namespace {
const char* const kNames[kEvalJointCount] = {"hip", "neck", "head", "rShldr", "rForeArm", "rHand", "lShldr", "lForeArm",
                                           "lHand", "rThigh", "rShin", "rFoot", "lThigh", "lShin", "lFoot"};

JointErrors Distances(const Eigen::Matrix<double, 3, kEvalJointCount>& a,
                      const Eigen::Matrix<double, 3, kEvalJointCount>& b) {
  JointErrors e;
  e.per_joint = (a - b).colwise().norm();
  e.mean = e.per_joint.mean();
  return e;
}
}  // namespace

const std::array<int, kEvalJointCount>& EvalJoints() {
  static const std::array<int, kEvalJointCount> joints = [] {
    std::array<int, kEvalJointCount> j;
    for (int k = 0; k < kEvalJointCount; ++k) j[k] = canonical::Joint(kNames[k]);
    return j;
  }();
  return joints;
}

const char* EvalJointName(int k) { return kNames[k]; }

Eigen::Matrix<double, 3, kEvalJointCount> EvalJointPositions(const JointTransforms& pose) {
  Eigen::Matrix<double, 3, kEvalJointCount> p;
  for (int k = 0; k < kEvalJointCount; ++k) p.col(k) = pose.positions[EvalJoints()[k]];
  return p;
}

Eigen::Matrix<double, 3, kEvalJointCount> EvalJointPositions(const double* row) {
  JointTransforms pose;
  ForwardKinematics(CanonicalArmature(), row, &pose);
  return EvalJointPositions(pose);
}

Keypoints2D AddPixelNoise(const Keypoints2D& k, double sigma_pixels, const Camera& camera, offline::Random* rng) {
  if (sigma_pixels <= 0) return k;
  const double sigma = sigma_pixels * camera.width / 1920.0;
  Keypoints2D out = k;
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    if (!k.visible(p)) continue;
    const double u = k.u(p) + rng->Normal(0.0, sigma) / camera.fx;  // u drawn first, then v
    const double v = k.v(p) + rng->Normal(0.0, sigma) / camera.fy;
    out.Set(p, static_cast<float>(u), static_cast<float>(v), k.confidence(p));
  }
  return out;
}

JointErrors ProcrustesError(const Eigen::Matrix<double, 3, kEvalJointCount>& predicted,
                            const Eigen::Matrix<double, 3, kEvalJointCount>& truth) {
  const Eigen::Matrix4d t = Eigen::umeyama(predicted, truth, true);
  const Eigen::Matrix<double, 3, kEvalJointCount> aligned =
      (t.topLeftCorner<3, 3>() * predicted).colwise() + t.topRightCorner<3, 1>();
  return Distances(aligned, truth);
}

JointErrors RootAlignedError(const Eigen::Matrix<double, 3, kEvalJointCount>& predicted,
                             const Eigen::Matrix<double, 3, kEvalJointCount>& truth) {
  const Eigen::Vector3d shift = truth.col(0) - predicted.col(0);
  return Distances(predicted.colwise() + shift, truth);
}

}  // namespace mocapnet

// ------------------------------------------------------------------ harness

namespace mocapnet {

namespace {

// Accumulates one method at one noise level.
struct Tally {
  MethodScores s;
  void Add(const JointErrors& pa, const JointErrors& root) {
    ++s.frames;
    s.mpjpe_pa += pa.mean;
    s.mpjpe_root += root.mean;
    s.per_joint_pa += pa.per_joint;
  }
  MethodScores Finish() const {
    MethodScores out = s;
    if (out.frames > 0) {
      out.mpjpe_pa /= out.frames;
      out.mpjpe_root /= out.frames;
      out.per_joint_pa /= out.frames;
    }
    return out;
  }
  void Merge(const Tally& other) {
    s.frames += other.s.frames;
    s.failed += other.s.failed;
    s.mpjpe_pa += other.s.mpjpe_pa;
    s.mpjpe_root += other.s.mpjpe_root;
    s.per_joint_pa += other.s.per_joint_pa;
    if (other.s.class_correct >= 0) s.class_correct = std::max(0, s.class_correct) + other.s.class_correct;
  }
};

using Joints = Eigen::Matrix<double, 3, kEvalJointCount>;


// The baselines' training knowledge.
struct Baselines {
  std::array<double, canonical::kChannelCount> mean_pose{};
  std::vector<float> nsdm;  // renders x nsdm::kFeatureSize
  std::vector<std::array<double, canonical::kChannelCount>> poses;

  int Nearest(const float* query) const {
    int best = 0;
    float best_distance = std::numeric_limits<float>::max();
    const int n = static_cast<int>(poses.size());
    for (int i = 0; i < n; ++i) {
      const float* row = nsdm.data() + static_cast<size_t>(i) * nsdm::kFeatureSize;
      float d = 0;
      for (int k = 0; k < nsdm::kFeatureSize; ++k) d += (row[k] - query[k]) * (row[k] - query[k]);
      if (d < best_distance) {
        best_distance = d;
        best = i;
      }
    }
    return best;
  }
};

Baselines BuildBaselines(const PoseLibrary& train, const EvaluationOptions& o) {
  Baselines b;
  for (int c = 0; c < canonical::kChannelCount; ++c) b.mean_pose[c] = train.poses.col(c).mean();
  for (int c = 0; c < 6; ++c) b.mean_pose[c] = 0.0;  // root: Procrustes and root alignment ignore it
  GeneratorOptions g = o.generator;
  g.repeats = 1;
  g.max_noise_pixels = 0;
  g.drop_probability = 0;
  g.seed = o.seed + 77;
  SampleGenerator gen(&train, g, ClassA(), 0x6261);
  Sample s;
  const std::int64_t want = std::min<std::int64_t>(o.baseline_renders, gen.epoch_size());
  for (std::int64_t i = 0; i < want; ++i) {
    if (!gen.Generate(0, i, &s)) continue;
    b.nsdm.insert(b.nsdm.end(), s.input.begin(), s.input.begin() + nsdm::kFeatureSize);
    b.poses.push_back(s.target);
  }
  return b;
}

std::string FileLabel(const std::string& path) { return std::filesystem::path(path).filename().string(); }

}  // namespace

Result<EvaluationReport> RunEvaluation(const Estimator& estimator, const std::vector<std::string>& files,
                                       const PoseLibrary* baseline_train, const EvaluationOptions& o) {
  if (files.empty()) return Status::InvalidArgument("no files to evaluate");
  if (o.noise_pixels.empty()) return Status::InvalidArgument("no noise levels");
  EvaluationReport report;
  report.classes = static_cast<int>(estimator.model().classes().size());
  report.noise_pixels = o.noise_pixels;
  std::optional<Baselines> baselines;
  if (baseline_train) baselines = BuildBaselines(*baseline_train, o);
  const std::vector<std::string> methods = {"mocapnet",          "mean pose",
                                            "nearest neighbour", "oracle",
                                            "mocapnet + refine", "mocapnet + refine, proportions auto",
                                            "mocapnet + refine, proportions true"};
  std::map<std::pair<int, int>, Tally> overall;  // (method, noise index)
  const int ry = CanonicalArmature().FindChannel(0, ChannelType::kYrotation);
  double estimate_seconds = 0, refine_seconds = 0;
  std::int64_t estimated_frames = 0;
  Estimator::Workspace ws;

  for (size_t file_index = 0; file_index < files.size(); ++file_index) {
    const std::string& file = files[file_index];
    LibraryOptions lo;
    lo.stride = o.stride;
    Result<PoseLibrary> lib = LoadPoseLibrary({file}, lo);
    if (!lib.ok()) return lib.status();
    GeneratorOptions g = o.generator;
    g.repeats = 1;
    g.max_noise_pixels = 0;
    g.drop_probability = 0;
    g.seed = o.seed;
    if (o.render_proportion_spread > 0) {
      offline::Random body_rng = offline::Random::FromSeed(o.seed * 104729 + file_index);
      for (double& f : g.body.factors) f = body_rng.Uniform(1 - o.render_proportion_spread, 1 + o.render_proportion_spread);
    }
    SampleGenerator gen(&*lib, g, ClassA(), 0x6576);
    FileScores fs{FileLabel(file), {}, g.body, {}};
    // The refiner through the rendered body ("proportions true").
    std::shared_ptr<const Refiner> true_refiner;
    if (o.refiner && o.proportions_true) {
      Result<std::shared_ptr<const Refiner>> r = o.refiner->WithProportions(g.body);
      if (!r.ok()) return r.status();
      true_refiner = *r;
    }
    std::map<std::pair<int, int>, Tally> tallies;
    offline::Random noise_rng = offline::Random::FromSeed(o.seed * 7919 + 13);
    std::vector<Sample> samples;
    const std::int64_t count = o.limit_frames > 0 ? std::min<std::int64_t>(o.limit_frames, gen.epoch_size()) : gen.epoch_size();
    Sample s;
    for (std::int64_t i = 0; i < count; ++i) {
      if (gen.Generate(0, i, &s)) samples.push_back(s);
    }
    for (size_t ni = 0; ni < o.noise_pixels.size(); ++ni) {
      std::vector<Keypoints2D> queries;
      for (const Sample& q : samples) {
        queries.push_back(AddPixelNoise(q.keypoints, o.noise_pixels[ni], g.camera, &noise_rng));
        ApplyPointMask(o.layout, &queries.back());
      }
      std::vector<PoseEstimate> estimates(queries.size());
      const auto t0 = std::chrono::steady_clock::now();
      estimator.Estimate(queries, estimates, &ws);
      estimate_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      estimated_frames += static_cast<std::int64_t>(queries.size());
      // Refined rows: method index -> refined estimates.
      std::map<int, std::vector<PoseEstimate>> refined;
      if (o.refiner) {
        refined[4] = estimates;
        const auto r0 = std::chrono::steady_clock::now();
        o.refiner->RefineFrames(queries, g.camera, refined[4]);
        refine_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - r0).count();
        if (o.proportions_auto) {
          const ProportionFit fit = o.refiner->EstimateProportions(queries, g.camera, estimates);
          fs.estimated.push_back(fit.proportions);
          Result<std::shared_ptr<const Refiner>> own = o.refiner->WithProportions(fit.proportions);
          if (!own.ok()) return own.status();
          refined[5] = estimates;
          (*own)->RefineFrames(queries, g.camera, refined[5]);
        }
        if (true_refiner) {
          refined[6] = estimates;
          true_refiner->RefineFrames(queries, g.camera, refined[6]);
        }
      }
      for (size_t k = 0; k < samples.size(); ++k) {
        const Joints truth = EvalJointPositions(samples[k].target.data());
        for (const auto& [method, rows] : refined) {
          Tally& r = tallies[{method, static_cast<int>(ni)}];
          r.s.method = methods[method];
          r.s.noise = o.noise_pixels[ni];
          if (rows[k].result != FrameResult::kOk) {
            ++r.s.failed;
          } else {
            const Joints predicted = EvalJointPositions(rows[k].channels.data());
            r.Add(ProcrustesError(predicted, truth), RootAlignedError(predicted, truth));
          }
        }
        Tally& net = tallies[{0, static_cast<int>(ni)}];
        net.s.method = methods[0];
        net.s.noise = o.noise_pixels[ni];
        if (net.s.class_correct < 0) net.s.class_correct = 0;
        if (estimates[k].result != FrameResult::kOk) {
          ++net.s.failed;
        } else {
          const Joints predicted = EvalJointPositions(estimates[k].channels.data());
          net.Add(ProcrustesError(predicted, truth), RootAlignedError(predicted, truth));
          net.s.class_correct += SectorOf(estimates[k].heading_degrees, report.classes) ==
                                 SectorOf(samples[k].target[ry], report.classes);
        }
        if (o.oracle) {
          Tally& oracle = tallies[{3, static_cast<int>(ni)}];
          oracle.s.method = methods[3];
          oracle.s.noise = o.noise_pixels[ni];
          const Joints same = EvalJointPositions(samples[k].target.data());
          oracle.Add(ProcrustesError(same, truth), RootAlignedError(same, truth));
        }
        if (!baselines) continue;
        const Joints mean = EvalJointPositions(baselines->mean_pose.data());
        Tally& mp = tallies[{1, static_cast<int>(ni)}];
        mp.s.method = methods[1];
        mp.s.noise = o.noise_pixels[ni];
        mp.Add(ProcrustesError(mean, truth), RootAlignedError(mean, truth));
        std::array<float, nsdm::kFeatureSize> query;
        Tally& nn = tallies[{2, static_cast<int>(ni)}];
        nn.s.method = methods[2];
        nn.s.noise = o.noise_pixels[ni];
        if (!ComputeNsdm(queries[k], query.data())) {
          ++nn.s.failed;
          continue;
        }
        const Joints nearest = EvalJointPositions(baselines->poses[baselines->Nearest(query.data())].data());
        nn.Add(ProcrustesError(nearest, truth), RootAlignedError(nearest, truth));
      }
    }
    for (const auto& [key, tally] : tallies) {
      fs.rows.push_back(tally.Finish());
      Tally& o_t = overall[key];
      o_t.s.method = tally.s.method;
      o_t.s.noise = tally.s.noise;
      o_t.Merge(tally);
    }
    report.files.push_back(std::move(fs));
  }
  for (const auto& [key, tally] : overall) report.overall.push_back(tally.Finish());
  report.estimator_frames_per_second = estimated_frames / std::max(1e-9, estimate_seconds);
  if (o.refiner) report.refine_milliseconds_per_frame = 1000.0 * refine_seconds / std::max<std::int64_t>(1, estimated_frames);
  return report;
}

namespace {
std::string Row(const MethodScores& s) {
  char line[256];
  std::string klass = "-";
  if (s.class_correct >= 0 && s.frames + s.failed > 0) {
    char k[32];
    std::snprintf(k, sizeof k, "%.1f%%", 100.0 * s.class_correct / std::max(1, s.frames));
    klass = k;
  }
  std::snprintf(line, sizeof line, "| %s | %g | %d | %d | %.1f | %.1f | %s |\n", s.method.c_str(), s.noise, s.frames,
                s.failed, s.mpjpe_pa, s.mpjpe_root, klass.c_str());
  return line;
}
const char* kHeader =
    "| method | noise σ (px) | frames | not estimated | MPJPE-PA (mm) | root-aligned MPJPE (mm) | class A right |\n"
    "|---|---|---|---|---|---|---|\n";
}  // namespace

// Mean |estimated - rendered| factor over the segments and files, per noise level.
std::vector<double> ProportionErrors(const EvaluationReport& r) {
  std::vector<double> error;
  for (const FileScores& f : r.files) {
    error.resize(std::max(error.size(), f.estimated.size()), 0.0);
    for (size_t n = 0; n < f.estimated.size(); ++n) {
      for (int s = 0; s < kProportionSegments; ++s) {
        error[n] += std::fabs(f.estimated[n].factors[s] - f.rendered.factors[s]) / (kProportionSegments * r.files.size());
      }
    }
  }
  return error;
}

std::string FormatEvaluationMarkdown(const EvaluationReport& r) {
  std::string out;
  for (const FileScores& f : r.files) {
    out += "### " + f.file + "\n\n";
    if (!f.rendered.canonical()) out += "rendered with proportions " + FormatBodyProportions(f.rendered) + "\n\n";
    for (size_t n = 0; n < f.estimated.size(); ++n) {
      char label[64];
      std::snprintf(label, sizeof label, "estimated proportions at σ = %g px: ", r.noise_pixels[n]);
      out += label + FormatBodyProportions(f.estimated[n]) + "\n\n";
    }
    out += kHeader;
    for (const MethodScores& s : f.rows) out += Row(s);
    out += "\n";
  }
  const std::vector<double> proportion_errors = ProportionErrors(r);
  for (size_t n = 0; n < proportion_errors.size(); ++n) {
    char line[160];
    std::snprintf(line, sizeof line, "proportions auto at σ = %g px: mean |estimated - rendered| factor %.3f\n\n",
                  r.noise_pixels[n], proportion_errors[n]);
    out += line;
  }
  out += "### All files\n\n" + std::string(kHeader);
  for (const MethodScores& s : r.overall) out += Row(s);
  out += "\n### Per joint, MPJPE-PA (mm), mocapnet\n\n| noise σ (px) |";
  for (int k = 0; k < kEvalJointCount; ++k) out += std::string(" ") + EvalJointName(k) + " |";
  out += "\n|---|";
  for (int k = 0; k < kEvalJointCount; ++k) out += "---|";
  out += "\n";
  double overall0 = 0;
  for (const MethodScores& s : r.overall) {
    if (s.method != "mocapnet") continue;
    char cell[32];
    std::snprintf(cell, sizeof cell, "| %g |", s.noise);
    out += cell;
    for (int k = 0; k < kEvalJointCount; ++k) {
      std::snprintf(cell, sizeof cell, " %.1f |", s.per_joint_pa(k));
      out += cell;
    }
    out += "\n";
    if (s.noise == 0) overall0 = s.mpjpe_pa;
  }
  char tail[160];
  std::snprintf(tail, sizeof tail, "\nestimator speed during the run: %.0f frames/s (batched, one thread)\n\n",
                r.estimator_frames_per_second);
  out += tail;
  if (r.refine_milliseconds_per_frame > 0) {
    std::snprintf(tail, sizeof tail, "refinement during the run: %.2f ms per frame (one thread)\n\n",
                  r.refine_milliseconds_per_frame);
    out += tail;
  }
  std::snprintf(tail, sizeof tail, "Overall MPJPE-PA at sigma = 0: %.1f mm\n", overall0);
  out += tail;
  return out;
}

std::string FormatEvaluationJson(const EvaluationReport& r) {
  using nlohmann::json;
  auto row = [](const MethodScores& s) {
    json per_joint = json::object();
    for (int k = 0; k < kEvalJointCount; ++k) per_joint[EvalJointName(k)] = s.per_joint_pa(k);
    json j = {{"method", s.method},     {"noise_px", s.noise},          {"frames", s.frames},
              {"not_estimated", s.failed}, {"mpjpe_pa_mm", s.mpjpe_pa}, {"mpjpe_root_aligned_mm", s.mpjpe_root},
              {"per_joint_pa_mm", per_joint}};
    if (s.class_correct >= 0) j["class_a_right"] = static_cast<double>(s.class_correct) / std::max(1, s.frames);
    return j;
  };
  json files = json::array();
  for (const FileScores& f : r.files) {
    json rows = json::array();
    for (const MethodScores& s : f.rows) rows.push_back(row(s));
    json file = {{"file", f.file}, {"rows", rows}, {"rendered_proportions", FormatBodyProportions(f.rendered)}};
    if (!f.estimated.empty()) {
      file["estimated_proportions"] = json::array();
      for (const BodyProportions& e : f.estimated) file["estimated_proportions"].push_back(FormatBodyProportions(e));
    }
    files.push_back(file);
  }
  json overall = json::array();
  for (const MethodScores& s : r.overall) overall.push_back(row(s));
  json report = {{"files", files}, {"overall", overall}, {"estimator_frames_per_second", r.estimator_frames_per_second}};
  if (r.refine_milliseconds_per_frame > 0) report["refine_milliseconds_per_frame"] = r.refine_milliseconds_per_frame;
  if (const std::vector<double> e = ProportionErrors(r); !e.empty()) report["proportion_factor_errors"] = e;
  return report.dump(2) + "\n";
}

}  // namespace mocapnet
