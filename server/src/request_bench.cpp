// Does JSON dominate? The cost of reading an estimate request (parse the
// JSON text, check it, map the keypoints) and of writing its reply (as text,
// what the service sends; as a DOM and its dump, as it was built before)
// against the cost of estimating its frames, per frame, for 1 and 64 frames
// per request.
//   build/bin/request_bench
#include <benchmark/benchmark.h>

#include "frame_reply.h"
#include "mocapnet/estimator.h"
#include "mocapnet/keypoint_json.h"
#include "request.h"
#include "testing.h"

namespace mocapnet::server {
namespace {

const testing::WalkFrames& Walk() {
  static const testing::WalkFrames walk = testing::MakeWalkFrames(64);
  return walk;
}

std::string RequestText(int frames) {
  return json({{"width", 1920}, {"height", 1080}, {"frames", testing::FramesJson(Walk(), 0, frames)}}).dump();
}

void BM_ReadEstimateRequest(benchmark::State& state) {
  const int frames = static_cast<int>(state.range(0));
  const std::string text = RequestText(frames);
  for (auto _ : state) {
    Result<json> request = ParseJson(text, "request");
    Result<ParsedFrames> parsed = ParseFrames(*FrameValues(*request), {std::nullopt, Coordinates::kAuto, Walk().camera, 0.1f});
    benchmark::DoNotOptimize(parsed->points.data());
  }
  state.SetItemsProcessed(state.iterations() * frames);
  state.counters["bytes_per_frame"] = static_cast<double>(text.size()) / frames;
}
BENCHMARK(BM_ReadEstimateRequest)->Arg(1)->Arg(64);

// The estimated frames of a reply (lambda 1.0) and its parts.
struct EstimatedReply {
  std::vector<std::string> classes;
  std::vector<PoseEstimate> estimates;
  std::vector<int> source;
  std::string refine = RefineJson(RefineOptions{}).dump();
  EstimateReplyParts Parts() const {
    return {.classes = classes, .lambda = 1.0, .source = source, .estimates = estimates, .refine_json = refine,
            .proportions = "off", .parse_ms = 0.0123, .estimate_ms = 1.5, .refine_ms = 0, .start = {}};
  }
};

const EstimatedReply& Estimated(int frames) {
  static std::map<int, EstimatedReply> replies;
  if (replies.count(frames)) return replies[frames];
  const std::shared_ptr<const PoseModel> model = *PoseModel::Load(MOCAPNET_SOURCE_DIR "/models/lambda-1.0");
  EstimatedReply& r = replies[frames];
  for (const PoseClass& c : model->classes()) r.classes.push_back(c.name);
  std::vector<Keypoints2D> points;
  for (int i = 0; i < frames; ++i) points.push_back(*ToInternal(Walk().people[i], Walk().camera));
  r.estimates.resize(frames);
  Estimator::Workspace ws;
  Estimator(model).Estimate(points, r.estimates, &ws);
  for (int i = 0; i < frames; ++i) r.source.push_back(i);
  return r;
}

void BM_WriteEstimateReply(benchmark::State& state) {
  const int frames = static_cast<int>(state.range(0));
  const EstimateReplyParts parts = Estimated(frames).Parts();
  for (auto _ : state) {
    std::string text = EstimateReplyText(parts);
    benchmark::DoNotOptimize(text.data());
  }
  state.SetItemsProcessed(state.iterations() * frames);
}
BENCHMARK(BM_WriteEstimateReply)->Arg(1)->Arg(64);

void BM_DumpEstimateReplyDom(benchmark::State& state) {
  const int frames = static_cast<int>(state.range(0));
  const EstimateReplyParts parts = Estimated(frames).Parts();
  for (auto _ : state) {
    std::string text = EstimateReplyJson(parts, 2.0).dump(-1, ' ', false, json::error_handler_t::replace);
    benchmark::DoNotOptimize(text.data());
  }
  state.SetItemsProcessed(state.iterations() * frames);
}
BENCHMARK(BM_DumpEstimateReplyDom)->Arg(1)->Arg(64);

void BM_Estimate(benchmark::State& state) {
  const int frames = static_cast<int>(state.range(0));
  const std::string dir = state.range(1) == 10 ? "/models/lambda-1.0" : "/models/lambda-2.0";
  static std::map<std::string, std::shared_ptr<const PoseModel>> models;
  if (!models.count(dir)) models[dir] = *PoseModel::Load(MOCAPNET_SOURCE_DIR + dir);
  const Estimator estimator(models[dir]);
  std::vector<Keypoints2D> points;
  for (int i = 0; i < frames; ++i) points.push_back(*ToInternal(Walk().people[i], Walk().camera));
  std::vector<PoseEstimate> out(frames);
  Estimator::Workspace ws;
  for (auto _ : state) {
    estimator.Estimate(points, out, &ws);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * frames);
}
// Args: frames per request, 10 x lambda.
BENCHMARK(BM_Estimate)->Args({1, 10})->Args({64, 10})->Args({1, 20})->Args({64, 20})->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace mocapnet::server

BENCHMARK_MAIN();
