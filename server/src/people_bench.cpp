// Frames per second per person through a real server (issue 22): 1, 2 or 3
// performers side by side (offline/scenes.h, the scenes of `mocapnet synth
// --scene` and `track-eval`), streamed into a "people": "all" session over
// HTTP on loopback, one frame per request (a live stream) or 30 at a time,
// causal filter, no refinement (the server's defaults). Wall time, since
// the work runs on the server's threads.
//
//   build/bin/people_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
//
// frames/s: video frames a session takes per second, each person's rate;
// person_frames/s: the same times the people in view.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <map>

#include "mocapnet/offline/procedural.h"
#include "mocapnet/offline/scenes.h"
#include "test_clients.h"

namespace mocapnet::server {
namespace {

using nlohmann::json;

constexpr int kFrames = 120;

Server& TheServer() {
  static std::unique_ptr<Server> server = [] {
    ServerOptions options = testing::TestOptions();
    return testing::StartServer(options);
  }();
  return *server;
}

// The scene's frames as request frames ({"people": [OpenPose persons]}).
const std::vector<json>& SceneFrames(int people) {
  static std::map<int, std::vector<json>> cache;
  std::vector<json>& frames = cache[people];
  if (!frames.empty()) return frames;
  static const PoseLibrary library = ProceduralWalkLibrary(120);
  SceneOptions options;
  options.layout = SceneLayout::kApart;
  options.frames = kFrames;
  std::vector<int> clips;
  for (int p = 0; p < people; ++p) clips.push_back(p % static_cast<int>(library.clip_first_pose.size()));
  Result<Scene> scene = RenderScene(library, clips, options);
  if (!scene.ok()) std::abort();
  for (const KeypointFrame& f : scene->frames) {
    json list = json::array();
    for (const DetectedPerson& p : f.people) {
      list.push_back({{"pose_keypoints_2d", p.body}, {"hand_left_keypoints_2d", p.left_hand},
                      {"hand_right_keypoints_2d", p.right_hand}});
    }
    frames.push_back({{"people", list}});
  }
  return frames;
}

// A keep-alive client without Nagle's delay (a request's head and body are
// separate writes; with the delay a one-frame request waits for an ACK).
httplib::Client Client() {
  httplib::Client c("127.0.0.1", TheServer().http_port());
  c.set_tcp_nodelay(true);
  c.set_keep_alive(true);
  c.set_read_timeout(60);
  return c;
}

void BM_AllSessionHttp(benchmark::State& state) {
  const int people = static_cast<int>(state.range(0)), chunk = static_cast<int>(state.range(1));
  const std::vector<json>& frames = SceneFrames(people);
  httplib::Client http = Client();
  int64_t sent = 0;
  for (auto _ : state) {
    const json open = {{"width", 1920}, {"height", 1080}, {"people", "all"}};
    const httplib::Result opened = http.Post("/v1/sessions", open.dump(), "application/json");
    if (!opened || opened->status != 201) {
      state.SkipWithError("cannot open a session");
      break;
    }
    const std::string id = json::parse(opened->body).value("session", "");
    for (int at = 0; at < kFrames; at += chunk) {
      json part = json::array();
      for (int f = at; f < std::min(kFrames, at + chunk); ++f) part.push_back(frames[f]);
      const json body = {{"frames", part}};
      const httplib::Result r = http.Post(("/v1/sessions/" + id + "/frames").c_str(), body.dump(), "application/json");
      if (!r || r->status != 200) state.SkipWithError("append refused");
    }
    http.Delete(("/v1/sessions/" + id).c_str());
    sent += kFrames;
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(sent), benchmark::Counter::kIsRate);
  state.counters["person_frames/s"] = benchmark::Counter(static_cast<double>(sent * people), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_AllSessionHttp)
    ->ArgNames({"people", "frames_per_request"})
    ->ArgsProduct({{1, 2, 3}, {1, 30}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mocapnet::server

BENCHMARK_MAIN();
