// Cost of the refinement (mocapnet/refine.h) per frame on one core, default
// options: body-only input (the 25 BODY25 points) with 5 px of noise, the
// network's pose played by the true pose with every body rotation off by
// up to 9 degrees. The limits are models/channel-limits.json.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <random>

#include "mocapnet/kinematics.h"
#include "mocapnet/refine.h"

namespace {

using namespace mocapnet;

struct Case {
  Keypoints2D seen;
  PoseEstimate network;
};

std::vector<Case> Cases(const Camera& camera, const ChannelLimits& limits) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0, 5), angle(0, 5);
  std::vector<Case> cases;
  JointTransforms t;
  for (int i = 0; i < 64; ++i) {
    PoseEstimate truth;
    truth.result = FrameResult::kOk;
    for (int k = 3; k < canonical::kChannelCount; ++k) {
      truth.channels[k] = 0.5 * (limits.lower[k] + limits.upper[k]) + 0.3 * (limits.upper[k] - limits.lower[k]) * std::sin(i + k);
    }
    truth.channels[2] = 2500 + 20 * i;
    ForwardKinematics(CanonicalArmature(), truth.channels.data(), &t);
    const auto world = ObservablePoints(t);
    Case c;
    for (int p = 0; p < keypoints::kBodyPoints; ++p) {
      const Eigen::Vector3d q = WorldToCamera(world[p]);
      c.seen.Set(p, static_cast<float>(q.x() / q.z() + noise(rng) / camera.fx), static_cast<float>(q.y() / q.z() + noise(rng) / camera.fy));
    }
    c.network = truth;
    for (int k = 3; k < canonical::kChannelCount; ++k) {
      if (limits.Refined(k)) c.network.channels[k] += angle(rng);
    }
    cases.push_back(c);
  }
  return cases;
}

void BM_RefineFrame(benchmark::State& state) {
  Result<ChannelLimits> limits = ReadChannelLimits(MOCAPNET_SOURCE_DIR "/models/channel-limits.json");
  if (!limits.ok()) {
    state.SkipWithError(limits.status().message().c_str());
    return;
  }
  RefineOptions o;
  o.iterations = static_cast<int>(state.range(0));
  Result<std::shared_ptr<const Refiner>> refiner = Refiner::Create(o, *limits);
  const Camera camera = Camera::ForFrame(1920, 1080);
  const std::vector<Case> cases = Cases(camera, *limits);
  size_t i = 0;
  double before = 0, after = 0;
  for (auto _ : state) {
    const Case& c = cases[i++ % cases.size()];
    PoseEstimate e = c.network;
    const RefineStats s = (*refiner)->Refine(c.seen, camera, nullptr, &e);
    before += s.initial_pixels;
    after += s.final_pixels;
    benchmark::DoNotOptimize(e);
  }
  state.counters["px_before"] = before / std::max<size_t>(i, 1);
  state.counters["px_after"] = after / std::max<size_t>(i, 1);
}
BENCHMARK(BM_RefineFrame)->Arg(5)->Arg(10)->Arg(20)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
