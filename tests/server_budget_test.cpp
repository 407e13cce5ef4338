// The memory budget of server/README.md ("Memory budget") held by the real
// mocapnet-server process while every limit is driven at once (issue 25).
//
// The server runs with small limits, so that the budget MemoryBudgetFor()
// computes from them (84 MiB) is small beside the machine and beside
// what any one limit would let through if it were missing (hundreds of MB).
// Then, from several threads and client addresses at once: bodies of the
// largest size with Content-Length and chunked, chunked bodies past it, bodies
// of tiny JSON values, sessions filled to their frame limit and their BVHs
// fetched on every thread, ZeroMQ messages queued past the request bytes, and
// ZeroMQ peers that never read their large replies. The server's peak
// resident memory (VmHWM, counted from its measured idle resident memory)
// must stay within the budget, and normal clients on both protocols must
// still be answered. Nothing is timed: every wait has a generous deadline,
// and every reply is checked against what each limit promises (the request
// budget may answer 503 server_busy to any body, which a slow machine makes
// more likely but never wrong).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "budget.h"
#include "raw_client.h"
#include "server_process.h"

namespace {

using nlohmann::json;
using mocapnet::server::MemoryBudget;
using mocapnet::server::MemoryBudgetFor;
using mocapnet::server::ServerOptions;
using mocapnet::server::testing::Chunked;
using mocapnet::server::testing::DeafDealer;
using mocapnet::server::testing::ErrorCode;
using mocapnet::server::testing::Post;
using mocapnet::server::testing::ProcStatusMb;
using mocapnet::server::testing::Raw;
using mocapnet::server::testing::RawReply;
using mocapnet::server::testing::ResetPeakRss;
using mocapnet::test_support::ServerProcess;
using std::chrono::seconds;

constexpr double kMiB = 1 << 20;
constexpr auto kReplyDeadline = seconds(120);  // a reply that does not come by then is a failure, not a slow machine

// The limits of this test; the server gets exactly these on its command line.
ServerOptions SmallLimits() {
  ServerOptions o;
  o.http_threads = 4;
  o.zmq_threads = 2;
  o.batching.workers = 2;
  o.max_body_bytes = 1 << 20;
  o.max_request_bytes = 4 << 20;
  o.max_frames_per_request = 128;
  o.sessions.max_sessions = 2;
  o.sessions.max_frames = 512;
  o.max_unread_zmq_bytes = 8 << 20;  // 1 MiB per peer
  o.max_connections_per_client = 8;
  return o;
}

std::vector<std::string> Arguments(const ServerOptions& o) {
  const auto n = [](auto v) { return std::to_string(v); };
  return {"--models", MOCAPNET_SOURCE_DIR "/models", "--http", "127.0.0.1:0", "--zmq", "tcp://127.0.0.1:0",
          "--log-json", "--threads", n(o.http_threads), "--zmq-threads", n(o.zmq_threads),
          "--compute-threads", n(o.batching.workers), "--max-body", n(o.max_body_bytes),
          "--max-request-bytes", n(o.max_request_bytes), "--max-frames-per-request", n(o.max_frames_per_request),
          "--max-sessions", n(o.sessions.max_sessions), "--max-session-frames", n(o.sessions.max_frames),
          "--max-unread-zmq-bytes", n(o.max_unread_zmq_bytes),
          "--max-connections-per-client", n(o.max_connections_per_client)};
}

json Frames(int count, int first = 0) { return mocapnet::server::testing::MovingFrames(count, first); }

// `prefix` + "{},{},..." + "]}", `bytes` long: a body of tiny JSON values.
std::string TinyValues(const std::string& prefix, size_t bytes) {
  std::string body = prefix + "{}";
  while (body.size() + 5 < bytes) body += ",{}";
  return body + "]}";
}

// One request on a connection of its own from `from`, its reply (status 0: none by the deadline).
RawReply Call(int port, const std::string& request, const char* from = "127.0.0.1") {
  Raw client(port, from);
  if (!client.connected() || !client.Send(request)) return RawReply{};
  return client.Read(std::chrono::duration_cast<std::chrono::milliseconds>(kReplyDeadline));
}

std::string Get(const std::string& path) { return "GET " + path + " HTTP/1.1\r\nHost: x\r\n\r\n"; }

// A chunked POST of `body` whose chunks keep coming until the server stops
// reading; the reply to it.
RawReply SendChunked(int port, const std::string& body, const char* from) {
  Raw client(port, from);
  client.Send("POST /v1/estimate HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n");
  client.Send(Chunked(body, 64 << 10));
  return client.Read(std::chrono::duration_cast<std::chrono::milliseconds>(kReplyDeadline));
}

// Collects the replies that were not what a limit promises.
class Unexpected {
 public:
  void Check(const std::string& what, const RawReply& r, int status, const std::string& code = "") {
    const bool busy = r.status == 503 && r.code() == "server_busy";  // the request budget, at any time
    if (busy || (r.status == status && (code.empty() || r.code() == code))) return;
    Add(what + ": HTTP " + std::to_string(r.status) + " " + r.body.substr(0, 200));
  }
  void Add(const std::string& line) {
    std::lock_guard<std::mutex> lock(mutex_);
    lines_.push_back(line);
  }
  std::vector<std::string> lines() {
    std::lock_guard<std::mutex> lock(mutex_);
    return lines_;
  }

 private:
  std::mutex mutex_;
  std::vector<std::string> lines_;
};

// A DEALER that reads its replies, every receive bounded by the reply deadline.
struct Dealer : mocapnet::server::testing::RawDealer {
  explicit Dealer(const std::string& endpoint)
      : RawDealer(endpoint, std::chrono::duration_cast<std::chrono::milliseconds>(kReplyDeadline)) {}
};

// A normal ZeroMQ client's health request: it retries after the delay a
// server_busy reply asks for (the request budget is shared by both fronts,
// and ZeroMQ refuses at once rather than wait), up to the reply deadline.
json ZmqHealth(const std::string& endpoint) {
  Dealer normal(endpoint);
  const auto deadline = std::chrono::steady_clock::now() + kReplyDeadline;
  json reply;
  do {
    normal.Send(R"({"op": "health"})");
    reply = normal.Receive();
    if (!reply.is_object() || ErrorCode(reply) != "server_busy") break;
    std::this_thread::sleep_for(seconds(reply.value("retry_after_s", 1)));
  } while (std::chrono::steady_clock::now() < deadline);
  return reply;
}

// The server's counter of ZeroMQ requests dropped for unread replies.
double ReplyBacklogDrops(int port) {
  const std::string name = "mocapnet_request_errors_total{protocol=\"zmq\",route=\"unread\",error=\"reply_backlog\"}";
  const RawReply metrics = Call(port, Get("/metrics"));
  const size_t at = metrics.body.find(name);
  return at == std::string::npos ? 0 : std::stod(metrics.body.substr(at + name.size()));
}

TEST(ServerBudget, EveryLimitDrivenAtOnceStaysInsideTheMemoryBudget) {
  const ServerOptions limits = SmallLimits();
  const MemoryBudget budget = MemoryBudgetFor(limits);
  ServerProcess server(Arguments(limits));
  const json listening = server.WaitForEvent("listening", 120);
  const int port = ServerProcess::HttpPort(listening);
  ASSERT_GT(port, 0);
  const std::string zmq_endpoint = listening.value("zmq", "");
  server.ReadLogInBackground();
  const std::string pid = std::to_string(server.pid());
  Unexpected unexpected;

  // Warm up every path once (each lambda on both compute workers, a
  // session's BVH), so that the baseline holds what an idle server that has
  // served keeps: its models, workspaces and threads.
  {
    std::vector<std::thread> warm;
    for (int i = 0; i < 4; ++i) {
      warm.emplace_back([&, i] {
        const std::string body = json{{"width", 640}, {"height", 480}, {"lambda", i % 2 ? 2.0 : 1.0}, {"frames", Frames(8)}}.dump();
        unexpected.Check("warm-up estimate", Call(port, Post("/v1/estimate", body)), 200);
      });
    }
    for (std::thread& t : warm) t.join();
    const RawReply opened = Call(port, Post("/v1/sessions", R"({"width": 640, "height": 480})"));
    ASSERT_EQ(opened.status, 201) << opened.body;
    const std::string id = opened.Json()["session"];
    ASSERT_EQ(Call(port, Post("/v1/sessions/" + id + "/frames", json{{"frames", Frames(16)}}.dump())).status, 200);
    ASSERT_EQ(Call(port, Get("/v1/sessions/" + id + "/bvh")).status, 200);
    ASSERT_EQ(Call(port, "DELETE /v1/sessions/" + id + " HTTP/1.1\r\nHost: x\r\n\r\n").status, 200);
  }
  ResetPeakRss(pid);
  const double baseline = ProcStatusMb(pid, "VmRSS:");
  ASSERT_GT(baseline, 0) << "no /proc/" << pid << "/status";

  // Every session, filled to its frame limit (one offline filter, which
  // keeps every unfiltered estimate, one causal); one more is refused.
  std::vector<std::string> sessions;
  for (int s = 0; s < limits.sessions.max_sessions; ++s) {
    const json open = {{"width", 640}, {"height", 480}, {"temporal", {{"filter", s % 2 ? "causal" : "offline"}}}};
    const RawReply opened = Call(port, Post("/v1/sessions", open.dump()));
    ASSERT_EQ(opened.status, 201) << opened.body;
    sessions.push_back(opened.Json()["session"]);
    const int step = limits.max_frames_per_request;
    for (int f = 0; f < limits.sessions.max_frames; f += step) {
      const RawReply appended = Call(port, Post("/v1/sessions/" + sessions.back() + "/frames", json{{"frames", Frames(step, f)}}.dump()));
      ASSERT_EQ(appended.status, 200) << appended.body;
    }
    unexpected.Check("append past the session's frame limit",
                     Call(port, Post("/v1/sessions/" + sessions.back() + "/frames", json{{"frames", Frames(1)}}.dump())),
                     413, "session_full");
  }
  unexpected.Check("one session more than --max-sessions", Call(port, Post("/v1/sessions", R"({"width": 640, "height": 480})")), 503,
                   "too_many_sessions");

  // The storm. HTTP attackers on two other addresses, as many connections
  // as there are HTTP threads.
  const size_t max_body = limits.max_body_bytes;
  const std::string tiny_values = TinyValues(R"({"width": 640, "height": 480, "frames": [], "junk": [)", max_body);
  const std::string empty_frames = TinyValues(R"({"width": 640, "height": 480, "frames": [)", max_body);
  // The largest body, of few frames: its bytes are what the limits bound, and
  // estimating few frames keeps the storm short on a loaded machine.
  std::string padded = json{{"width", 640}, {"height", 480}, {"frames", Frames(8)}}.dump();
  padded.insert(padded.size() - 1, ", \"pad\": \"" + std::string(max_body - padded.size() - 16, ' ') + "\"");
  std::atomic<int> storming{0};
  std::vector<std::thread> storm;
  for (int c = 0; c < limits.http_threads; ++c) {
    storm.emplace_back([&, c] {
      const char* from = c % 2 ? "127.0.0.2" : "127.0.0.3";
      ++storming;
      for (int round = 0; round < 2; ++round) {
        unexpected.Check("tiny values, Content-Length", Call(port, Post("/v1/estimate", tiny_values), from), 413, "body_too_large");
        unexpected.Check("empty frames, chunked", SendChunked(port, empty_frames, from), 413, "too_many_frames");
        unexpected.Check("chunked past --max-body", SendChunked(port, std::string(max_body + max_body / 2, ' '), from), 413, "body_too_large");
        unexpected.Check("largest body, Content-Length", Call(port, Post("/v1/estimate", padded), from), 200);
        const RawReply bvh = Call(port, Get("/v1/sessions/" + sessions[(c + round) % sessions.size()] + "/bvh"), from);
        unexpected.Check("full session's BVH", bvh, 200);
      }
    });
  }
  // ZeroMQ: largest messages queued past the request bytes (each answered
  // or refused server_busy), and peers that never read a session's BVH.
  storm.emplace_back([&] {
    Dealer queue(zmq_endpoint);
    json message = json::parse(padded);
    message["op"] = "estimate";
    const int count = 4 * static_cast<int>(limits.max_request_bytes / max_body);
    ++storming;
    for (int i = 0; i < count; ++i) queue.Send(message.dump());
    for (int i = 0; i < count; ++i) {
      const json reply = queue.Receive();
      const int status = reply.is_object() ? reply.value("status", 0) : 0;
      if (reply.is_null()) {
        unexpected.Add("queued ZeroMQ estimate: no reply within the deadline");
        break;
      }
      if (status != 200 && ErrorCode(reply) != "server_busy") unexpected.Add("queued ZeroMQ estimate: " + reply.dump().substr(0, 200));
    }
  });
  std::vector<std::unique_ptr<DeafDealer>> deaf;
  for (int p = 0; p < 3; ++p) {
    deaf.push_back(std::make_unique<DeafDealer>(zmq_endpoint));
    for (int i = 0; i < 60; ++i) deaf.back()->Send(json{{"op", "session.bvh"}, {"session", sessions[i % 2]}}.dump());
  }

  // Normal clients, while the storm goes on: answered at all (no deadline on speed).
  while (storming < limits.http_threads + 1) std::this_thread::yield();
  const RawReply health = Call(port, Get("/healthz"));
  const json zmq_health = ZmqHealth(zmq_endpoint);
  for (std::thread& t : storm) t.join();

  // The peers that do not read are cut off (a bound, not an allowance).
  // Their requests may have been refused server_busy while the storm held
  // the request bytes, so they keep asking until the bound is seen.
  const auto deadline = std::chrono::steady_clock::now() + kReplyDeadline;
  while (ReplyBacklogDrops(port) == 0 && std::chrono::steady_clock::now() < deadline) {
    for (auto& peer : deaf) peer->Send(json{{"op", "session.bvh"}, {"session", sessions[0]}}.dump());
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const double drops = ReplyBacklogDrops(port);
  const double peak = ProcStatusMb(pid, "VmHWM:") - baseline;
  std::printf(
      "baseline %.0f MiB; peak above it %.0f MiB; budget %.0f MiB (requests %.0f, replies %.0f, sessions %.0f, "
      "unread ZeroMQ %.0f); ZeroMQ requests dropped for unread replies: %.0f\n",
      baseline, peak, budget.total() / kMiB, budget.requests / kMiB, budget.replies / kMiB, budget.sessions / kMiB,
      budget.zmq_unread / kMiB, drops);

  EXPECT_EQ(health.status, 200) << "GET /healthz during the storm";
  EXPECT_EQ(zmq_health.value("status", 0), 200) << "ZeroMQ health during the storm: " << zmq_health.dump();
  for (const std::string& line : unexpected.lines()) ADD_FAILURE() << line;
  EXPECT_GT(drops, 0) << "the peers that do not read were never cut off";
  EXPECT_LE(peak, budget.total() / kMiB) << "peak resident memory above the idle baseline exceeds the memory budget";
  deaf.clear();
  EXPECT_EQ(server.StopWith(SIGTERM, 120), 0);
}

}  // namespace
