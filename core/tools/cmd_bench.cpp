// mocapnet bench: estimator speed per lambda on realistic keypoints.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "commands.h"
#include "model_options.h"
#include "mocapnet/estimator.h"
#include "mocapnet/offline/dataset.h"
#include "mocapnet/offline/procedural.h"

namespace mocapnet::tools {

namespace {

using Clock = std::chrono::steady_clock;

std::vector<Keypoints2D> BenchFrames(int count) {
  const PoseLibrary library = ProceduralWalkLibrary(240);
  SampleGenerator gen(&library, GeneratorOptions{}, ClassA(), 0);
  std::vector<Keypoints2D> frames;
  Sample s;
  for (std::int64_t i = 0; static_cast<int>(frames.size()) < count; ++i) {
    if (gen.Generate(0, i, &s)) frames.push_back(s.keypoints);
  }
  return frames;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void BenchModel(const std::string& dir, WeightKind weights, const std::vector<Keypoints2D>& frames, int repeats) {
  Result<std::shared_ptr<const PoseModel>> model = PoseModel::Load(dir, weights);
  if (!model.ok()) {
    std::printf("| %s | not loadable: %s |\n", dir.c_str(), model.status().message().c_str());
    return;
  }
  const Estimator estimator(*model);
  Estimator::Workspace ws;
  std::vector<PoseEstimate> out(frames.size());
  estimator.Estimate(frames, out, &ws);  // warm up: grow the workspace
  // Single frames, one call each.
  std::vector<double> single;
  for (int r = 0; r < repeats; ++r) {
    for (const Keypoints2D& f : frames) {
      const auto t0 = Clock::now();
      out[0] = estimator.EstimateOne(f, &ws);
      single.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
    }
  }
  const double latency = Median(single);
  std::printf("| %.1f | %s | %lld | %.3f ms | %.0f Hz |", (*model)->lambda(), std::string(WeightKindName(weights)).c_str(),
              static_cast<long long>((*model)->ParameterCount()), latency * 1e3, 1.0 / latency);
  for (int batch : {8, 64, 256}) {
    std::vector<double> rates;
    for (int r = 0; r < repeats; ++r) {
      const auto t0 = Clock::now();
      int done = 0;
      for (size_t first = 0; first + batch <= frames.size(); first += batch) {
        estimator.Estimate({frames.data() + first, static_cast<size_t>(batch)}, {out.data() + first, static_cast<size_t>(batch)}, &ws);
        done += batch;
      }
      rates.push_back(done / std::chrono::duration<double>(Clock::now() - t0).count());
    }
    std::printf(" %.0f |", Median(rates));
  }
  std::printf("\n");
}

}  // namespace

int RunBench(const std::vector<std::string>& argv) {
  Args args("mocapnet bench [--lambda L|all] [--weights KIND|all] [--models DIR] [--frames N] [--repeats R]",
            "Times the whole estimator (NSDM, class A, class ensemble, decoding) on keypoints rendered from\n"
            "a generated walk, one thread: the median single-frame latency, and the median throughput of\n"
            "batched calls. Prints a Markdown table. --weights all times fp32, bf16 and int8 in turn.");
  args.Option("--frames", 1, "512", "frames per repetition (a multiple of 256 uses every batch fully)")
      .Option("--repeats", 1, "5", "repetitions; medians are reported");
  AddModelOptions(&args);
  if (int code = ParseOrExit("bench", &args, argv); code >= 0) return code;
  Result<int> count = args.Integer("--frames", 256, 1000000);
  Result<int> repeats = args.Integer("--repeats", 1, 1000);
  if (!count.ok()) return Fail("bench", count.status());
  if (!repeats.ok()) return Fail("bench", repeats.status());
  const std::string models = args.Has("--models") ? args.Get("--models") : DefaultModelsFolder();
  std::vector<std::string> dirs;
  if (args.Get("--lambda") == "all") {
    for (const auto& entry : std::filesystem::directory_iterator(models)) {
      if (std::filesystem::exists(entry.path() / "manifest.json")) dirs.push_back(entry.path().string());
    }
    std::sort(dirs.begin(), dirs.end());
  } else {
    Result<double> lambda = args.Number("--lambda", kMinLambda, kMaxLambda);
    if (!lambda.ok()) return Fail("bench", lambda.status());
    dirs.push_back(ModelDir(models, *lambda));
  }
  if (dirs.empty()) return Fail("bench", Status::NotFound(models + ": no model directories"));
  std::vector<WeightKind> kinds(std::begin(kWeightKinds), std::end(kWeightKinds));
  if (args.Get("--weights") != "all") {
    Result<WeightKind> weights = WeightsOption(args);
    if (!weights.ok()) return Fail("bench", weights.status());
    kinds = {*weights};
  }
  const std::vector<Keypoints2D> frames = BenchFrames(*count);
  std::printf("| lambda | weights | parameters | single frame | single-frame rate | batch 8 frames/s | batch 64 frames/s | batch 256 frames/s |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const std::string& dir : dirs) {
    for (WeightKind kind : kinds) BenchModel(dir, kind, frames, *repeats);
  }
  return 0;
}

}  // namespace mocapnet::tools
