// Training-sample generation speed, to compare with the trainer's rate.
// Uses the real CMU files when MOCAPNET_DATA names the data root (with
// models/cmu-split.txt relative to the working directory), else a generated
// swing motion on the canonical armature.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>

#include "mocapnet/offline/dataset.h"

namespace {

using namespace mocapnet;

const PoseLibrary& Library() {
  static const PoseLibrary library = [] {
    if (const char* root = std::getenv("MOCAPNET_DATA")) {
      Result<std::vector<std::string>> files = ReadSplitList("models/cmu-split.txt", root, "train");
      if (files.ok()) {
        Result<PoseLibrary> lib = LoadPoseLibrary(*files, LibraryOptions{});
        if (lib.ok()) return *lib;
      }
    }
    const Armature& a = CanonicalArmature();
    PoseLibrary lib;
    lib.clip_names = {"swing"};
    lib.clip_first_pose = {0};
    lib.poses = MotionMatrix::Zero(500, a.channel_count());
    for (int f = 0; f < 500; ++f) {
      lib.poses(f, a.first_channel[canonical::Joint("rShldr")] + 1) = 40 * std::sin(f * 0.1);
      lib.poses(f, a.first_channel[canonical::Joint("lThigh")] + 1) = -30 * std::sin(f * 0.1);
    }
    return lib;
  }();
  return library;
}

void BM_GenerateSamples(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  SampleGenerator gen(&Library(), GeneratorOptions{}, HeadingSectors(2)[1], 1);
  const int batch = 1024;
  std::vector<float> inputs(batch * nsdm::kInputSize);
  std::vector<double> targets(batch * canonical::kChannelCount);
  std::int64_t first = 0, made = 0;
  for (auto _ : state) {
    made += gen.GenerateBatch(0, first, batch, inputs.data(), targets.data(), threads);
    first += batch;
  }
  state.SetItemsProcessed(made);
  state.counters["poses"] = Library().pose_count();
}
BENCHMARK(BM_GenerateSamples)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
