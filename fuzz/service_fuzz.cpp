// The service: request bodies of every route, called on a Service built
// once on a tiny model, the way the HTTP front calls it (body text ->
// ParseJson -> operation), and whole ZeroMQ messages through
// ZmqFront::Handle (text -> ParseJson -> op dispatch -> reply text), without
// sockets. The first byte chooses the route, the rest is the body:
//   0 POST /v1/estimate   1 POST /v1/bvh   2 POST /v1/sessions
//   3 POST /v1/sessions/{id}/frames on a fresh session, then its BVH
//   4 a ZeroMQ message
// Sessions are closed again after each input, so inputs stay independent
// and the session limit is never reached. A session must keep every frame
// an append accepted: its BVH holds them all (plus the T-pose frame).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>

#include "log.h"
#include "metrics.h"
#include "mocapnet/bvh.h"
#include "mocapnet/keypoint_json.h"
#include "service.h"
#include "tiny_model.h"
#include "zmq_front.h"

using namespace mocapnet;
using namespace mocapnet::server;

namespace {

Metrics* metrics;
Logger* logger;
Service* service;
ZmqFront* zmq_front;

[[noreturn]] void Fail(const std::string& what) {
  std::fprintf(stderr, "%s\n", what.c_str());
  std::abort();
}

// The HTTP front's reading of a body: empty is {}, otherwise JSON within
// the request limits; nullopt when refused.
std::optional<json> Body(const std::string& text) {
  if (text.empty()) return json::object();
  json body;
  if (service->ParseRequest(text, "request body", &body)) return std::nullopt;
  return body;
}

void CloseOpened(const Reply& reply) {
  if (reply.status == 201) (void)service->CloseSession(reply.body["session"].get<std::string>());
}

void AppendToFreshSession(const json& body) {
  const Reply opened = service->OpenSession({{"width", 1920}, {"height", 1080}});
  if (opened.status != 201) Fail("cannot open a session: " + opened.body.dump());
  const std::string id = opened.body["session"].get<std::string>();
  const Reply appended = service->AppendFrames(id, body);
  const Reply bvh = service->SessionBvh(id, json::object());
  (void)service->CloseSession(id);
  if (appended.status != 200) return;
  const int total = appended.body["total_frames"].get<int>();
  if (total != static_cast<int>(appended.body["frames"].size())) Fail("append reply lost frames");
  Result<Motion> motion = ParseBvh(bvh.file, "session BVH");
  if (!motion.ok()) Fail("the session BVH does not parse: " + motion.status().ToString());
  if (motion->frame_count() != total + 1) {
    Fail("the session BVH holds " + std::to_string(motion->frame_count()) + " frames, expected " +
         std::to_string(total + 1));
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  ServerOptions options;
  options.batching.enabled = false;              // no batching wait per request
  options.reorder_wait = std::chrono::milliseconds(1);  // an out-of-order append must not stall the fuzzer
  options.zmq_threads = 0;                        // Handle() only, no workers
  metrics = new Metrics();
  logger = new Logger(LogLevel::kOff, false);
  service = new Service({fuzzing::TinyModel()}, std::move(AccessControl::Create(options.access)).value(), options,
                        metrics, logger);
  zmq_front = new ZmqFront(service, metrics, logger);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const int route = data[0] % 5;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (route == 4) {
    std::string op, error_code;
    int status = 0;
    const std::string reply = zmq_front->Handle(text, "fuzz", &op, &status, &error_code);
    const json parsed = json::parse(reply, nullptr, false);
    if (parsed.is_discarded() || !parsed.is_object()) Fail("the ZeroMQ reply is not a JSON object: " + reply);
    if (op == "session.open" && status == 201) (void)service->CloseSession(parsed["session"].get<std::string>());
    return 0;
  }
  const std::optional<json> body = Body(text);
  if (!body) return 0;
  switch (route) {
    case 0: (void)service->Estimate(*body); break;
    case 1: (void)service->Convert(*body); break;
    case 2: CloseOpened(service->OpenSession(*body)); break;
    case 3: AppendToFreshSession(*body); break;
  }
  return 0;
}
