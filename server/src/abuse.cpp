// mocapnet-abuse: the attacks of issue 25 against a running mocapnet-server
// on loopback (scripts/abuse.sh starts the server and runs this). For each
// attack it prints what the server did, whether that is what the server
// promises (server/README.md, "Threat model"), the server's memory, and
// whether a normal client (GET /healthz from 127.0.0.1, attackers use
// 127.0.0.2) was answered within 1 s all along. Every attack is bounded in
// bytes and time; --short scales the volumes down for CI. Exit status 1 if
// any attack was not answered as promised or the normal client was not served.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <functional>
#include <future>
#include <thread>
#include <vector>
#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "args.h"
#include "budget.h"
#include "raw_client.h"

// After every Eigen header (see http_front.h).
#include <httplib.h>

namespace {

using mocapnet::server::testing::Chunked;
using mocapnet::server::testing::MovingFrames;
using mocapnet::server::testing::DeafDealer;
using mocapnet::server::testing::ErrorCode;
using mocapnet::server::testing::Post;
using mocapnet::server::testing::ProcStatusMb;
using Zmq = mocapnet::server::testing::RawDealer;
using mocapnet::server::testing::Raw;
using mocapnet::server::testing::RawReply;
using mocapnet::server::testing::ResetPeakRss;
using nlohmann::json;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

constexpr const char* kAttacker = "127.0.0.2";

struct Target {
  int port = 0;
  std::string zmq, pid, key, other_key;
  bool short_run = false;
  std::string Auth() const { return "Authorization: Bearer " + key + "\r\n"; }
  // `full` in a full run, `brief` with --short.
  int Scale(int full, int brief) const { return short_run ? brief : full; }
};

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

// GET /healthz from 127.0.0.1 every 100 ms while an attack runs.
class NormalClient {
 public:
  explicit NormalClient(int port) : thread_([this, port] { Loop(port); }) {}
  ~NormalClient() { Stop(); }
  void Stop() {
    done_ = true;
    if (thread_.joinable()) thread_.join();
  }
  // "12 probes, worst 8 ms" and whether every probe was answered within 1 s.
  std::string Summary(bool* ok) {
    Stop();
    *ok = failures_ == 0 && worst_ms_ < 1000;
    return std::to_string(probes_) + " probes, worst " + std::to_string(worst_ms_) + " ms" +
           (failures_ ? ", " + std::to_string(failures_) + " unanswered" : "");
  }

 private:
  void Loop(int port) {
    while (!done_) {
      httplib::Client client("127.0.0.1", port);
      client.set_connection_timeout(1);
      client.set_read_timeout(1);
      const auto start = Clock::now();
      const auto r = client.Get("/healthz");
      const int ms = static_cast<int>(Seconds(start) * 1000);
      ++probes_;
      if (!r || r->status != 200) ++failures_;
      worst_ms_ = std::max(worst_ms_.load(), ms);
      std::this_thread::sleep_for(milliseconds(100));
    }
  }
  std::atomic<bool> done_{false};
  std::atomic<int> probes_{0}, failures_{0}, worst_ms_{0};
  std::thread thread_;
};

struct Outcome {
  std::string did;  // what the server did
  bool ok = false;  // as promised
};

std::string Status(const RawReply& r) { return r.status ? std::to_string(r.status) + " " + r.code() : "no reply"; }

// n frames of a moving figure, BODY25 with hands.
json Frames(int n) { return MovingFrames(n, 0, true); }

Outcome DeepNesting(const Target& t) {
  const std::string deep = std::string(60000, '[') + std::string(60000, ']');
  Raw http(t.port, kAttacker);
  http.Send(Post("/v1/estimate", R"({"width": 640, "height": 480, "frames": [], "format": )" + deep + "}", t.Auth()));
  const RawReply r = http.Read();
  Zmq z(t.zmq);
  z.Send(R"({"op": "estimate", "key": ")" + t.key + R"(", "width": 640, "height": 480, "format": )" + deep + "}");
  const std::string zmq_code = ErrorCode(z.Receive());
  return {"HTTP " + Status(r) + ", ZeroMQ " + zmq_code, r.code() == "invalid_json" && zmq_code == "invalid_json"};
}

// Sends `head`, then `piece` until `bytes` are sent or the server closes; the reply.
RawReply Stream(const Target& t, const std::string& head, const std::string& piece, size_t bytes, size_t* sent) {
  Raw client(t.port, kAttacker);
  client.Send(head);
  RawReply reply;
  auto writing = std::async(std::launch::async, [&] {
    for (*sent = 0; *sent < bytes && client.Send(piece);) *sent += piece.size();
  });
  reply = client.Read(milliseconds(30000));
  writing.wait();
  return reply;
}

Outcome ChunkedBody(const Target& t) {
  size_t sent = 0;
  const std::string chunk = Chunked(std::string(64 << 10, ' '), 64 << 10);
  const RawReply r = Stream(t, "POST /v1/estimate HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n",
                            chunk.substr(0, chunk.size() - 5), static_cast<size_t>(t.Scale(20, 12)) << 20, &sent);
  return {Status(r) + " after " + std::to_string(sent >> 20) + " MB sent", r.code() == "body_too_large"};
}

Outcome NoLength(const Target& t) {
  size_t sent = 0;
  const RawReply r = Stream(t, "POST /v1/estimate HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\r\n",
                            std::string(64 << 10, ' '), static_cast<size_t>(t.Scale(100, 20)) << 20, &sent);
  return {Status(r) + " after " + std::to_string(sent >> 20) + " MB sent", r.code() == "length_required"};
}

Outcome HeaderFlood(const Target& t) {
  std::string thousand;
  for (int i = 0; i < 1000; ++i) thousand += "X-Flood: " + std::string(89, 'a') + "\r\n";
  size_t sent = 0;
  const RawReply r = Stream(t, "GET /healthz HTTP/1.1\r\nHost: x\r\n", thousand,
                            static_cast<size_t>(t.Scale(1000, 100)) * thousand.size(), &sent);
  return {Status(r) + " after " + std::to_string(sent / 100) + " headers", r.code() == "headers_too_large"};
}

std::string MemoryAfter(const Target& t, double before) {
  char text[96];
  std::snprintf(text, sizeof text, "; RSS %.0f MB, peak +%.0f MB", ProcStatusMb(t.pid, "VmRSS:"),
                ProcStatusMb(t.pid, "VmHWM:") - before);
  return text;
}

Outcome EmptyFrames(const Target& t) {
  std::string body = "{\"frames\":[{}";
  while (body.size() + 5 < (8u << 20)) body += ",{}";
  body += "]}";
  const std::string request = Post("/v1/estimate", body, t.Auth());
  const int clients = t.Scale(8, 4);
  ResetPeakRss(t.pid);
  const double before = ProcStatusMb(t.pid, "VmRSS:");
  std::vector<std::future<RawReply>> replies;
  for (int i = 0; i < clients; ++i) {
    replies.push_back(std::async(std::launch::async, [&] {
      Raw client(t.port, kAttacker);
      client.Send(request);
      return client.Read(milliseconds(60000));
    }));
  }
  int refused = 0;
  for (auto& r : replies) refused += r.get().code() == "too_many_frames";
  return {std::to_string(refused) + "/" + std::to_string(clients) + " 413 too_many_frames" + MemoryAfter(t, before),
          refused == clients};
}

Outcome Slowloris(const Target& t) {
  const int connections = 70, seconds = t.Scale(15, 4);
  std::atomic<int> timed_out{0}, refused{0};
  std::vector<std::thread> slow;
  for (int i = 0; i < connections; ++i) {
    slow.emplace_back([&] {
      Raw attacker(t.port, kAttacker);
      const std::string head = "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: " + std::string(200, 'a');
      const auto end = Clock::now() + std::chrono::seconds(seconds);
      for (size_t at = 0; at < head.size() && Clock::now() < end; ++at) {
        const RawReply r = attacker.Read(milliseconds(1000));
        if (r.code() == "request_timeout") ++timed_out;
        if (r.code() == "too_many_connections") ++refused;
        if (r.status != 0 || !attacker.Send(head.substr(at, 1))) break;
      }
    });
  }
  for (std::thread& s : slow) s.join();
  return {std::to_string(refused) + " refused 503 too_many_connections, " + std::to_string(timed_out) +
              " cut off 408 request_timeout within " + std::to_string(seconds) + " s",
          refused > 0};
}

// The requests a connection may carry, as a reply's "Keep-Alive: timeout=T, max=N" says; 0 if it says none.
int KeepAliveMax(const std::string& headers) {
  const size_t at = headers.find("Keep-Alive: ");
  const size_t max = at == std::string::npos ? at : headers.find("max=", at);
  return max == std::string::npos ? 0 : std::atoi(headers.c_str() + max + 4);
}

// Pipelined requests past what the connection carries: every one up to its
// Keep-Alive max is answered in order, the last with "Connection: close",
// and the connection then closes (the rest unanswered, as HTTP lets a
// server do; the client resends them on a new connection).
Outcome Pipelining(const Target& t) {
  Raw client(t.port, kAttacker);
  std::string six;
  for (int i = 0; i < 6; ++i) six += "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n";
  client.Send(six);
  int first = 0, carried = 0;
  for (RawReply r; first < 6 && (r = client.Read(milliseconds(5000))).status == 200; ++first) {
    if (first == 0) carried = KeepAliveMax(r.headers);
  }
  const int allowed = carried - first, beyond = 200;
  std::string many;
  const std::string auth = t.Auth();
  for (int i = 0; i < allowed + beyond; ++i) {
    many += i % 2 == 0 ? "POST /v1/sessions HTTP/1.1\r\nHost: x\r\n" + auth + "Content-Length: 14\r\n\r\n{\"lambda\": 7}\n"
                       : "GET /v1/models HTTP/1.1\r\nHost: x\r\n" + auth + "\r\n";
  }
  auto writing = std::async(std::launch::async, [&] { client.Send(many); });
  int second = 0;
  bool last_closing = false;
  for (RawReply r; second < allowed + beyond && (r = client.Read(milliseconds(5000))).status != 0; ++second) {
    last_closing = r.headers.find("Connection: close") != std::string::npos;
  }
  writing.wait();
  return {std::to_string(first) + "/6 and " + std::to_string(second) + "/" + std::to_string(allowed + beyond) +
              " replies, the connection's max=" + std::to_string(carried) + (last_closing ? ", the last closing" : ""),
          first == 6 && carried > first && second == allowed && last_closing};
}

Outcome ZmqQueuedBytes(const Target& t) {
  const int requests = t.Scale(150, 12);
  const std::string message =
      R"({"op": "estimate", "key": ")" + t.key + R"(", "width": 640, "height": 480, "frames": [], "pad": ")" +
      std::string(7300000, 'x') + "\"}";
  ResetPeakRss(t.pid);
  const double before = ProcStatusMb(t.pid, "VmRSS:");
  Zmq z(t.zmq);
  for (int i = 0; i < requests; ++i) z.Send(message);
  int busy = 0, answered = 0;
  for (; answered < requests; ++answered) {
    const json reply = z.Receive();
    if (reply.is_discarded() || reply.is_null()) break;
    busy += ErrorCode(reply) == "server_busy";
  }
  // The promise: every request answered, and the queue within the request term of the
  // memory budget (budget.h) of the default options abuse.sh runs the server with.
  const double budget_mb = mocapnet::server::MemoryBudgetFor(mocapnet::server::ServerOptions{}).requests / 1048576.0;
  const double peak_mb = ProcStatusMb(t.pid, "VmHWM:") - before;
  return {std::to_string(answered) + "/" + std::to_string(requests) + " answered, " + std::to_string(busy) +
              " 503 server_busy" + MemoryAfter(t, before),
          answered == requests && peak_mb < budget_mb};
}

Outcome ZmqUnreadReplies(const Target& t) {
  Zmq setup(t.zmq);
  setup.Send(json{{"op", "session.open"}, {"key", t.key}, {"width", 1920}, {"height", 1080}}.dump());
  const std::string id = setup.Receive().value("session", "");
  const json append = {{"op", "session.append"}, {"key", t.key}, {"session", id}, {"frames", Frames(600)}};
  for (int i = 0; i < 3; ++i) {
    setup.Send(append.dump());
    setup.Receive();
  }
  ResetPeakRss(t.pid);
  const double before = ProcStatusMb(t.pid, "VmRSS:");
  DeafDealer deaf(t.zmq);
  const std::string request = json{{"op", "session.bvh"}, {"key", t.key}, {"session", id}}.dump();
  const int requests = t.Scale(500, 100);
  for (int i = 0; i < requests; ++i) deaf.Send(request);
  std::this_thread::sleep_for(milliseconds(t.Scale(3000, 1000)));
  const auto start = Clock::now();
  Zmq other(t.zmq);
  other.Send(R"({"op": "health"})");
  const bool healthy = other.Receive().value("status", 0) == 200;
  const int health_ms = static_cast<int>(Seconds(start) * 1000);
  setup.Send(json{{"op", "session.close"}, {"key", t.key}, {"session", id}}.dump());
  setup.Receive();
  return {std::to_string(requests) + " unread session.bvh (1800 frames): other peer's health in " +
              std::to_string(health_ms) + " ms" + MemoryAfter(t, before),
          healthy && health_ms < 1000};
}

Outcome OtherKeysSession(const Target& t) {
  httplib::Client http("127.0.0.1", t.port);
  http.set_read_timeout(10);
  const auto opened = http.Post("/v1/sessions", {{"Authorization", "Bearer " + t.key}},
                                R"({"width": 640, "height": 480})", "application/json");
  if (!opened || opened->status != 201) return {"could not open a session", false};
  const std::string id = json::parse(opened->body)["session"];
  const httplib::Headers theirs = {{"Authorization", "Bearer " + t.other_key}};
  std::string did;
  bool ok = true;
  for (const auto& r : {http.Post("/v1/sessions/" + id + "/frames", theirs, R"({"frames": []})", "application/json"),
                        http.Get("/v1/sessions/" + id + "/bvh", theirs), http.Delete("/v1/sessions/" + id, theirs)}) {
    did += (did.empty() ? "" : ", ") + std::to_string(r ? r->status : 0);
    ok = ok && r && r->status == 404;
  }
  http.Delete("/v1/sessions/" + id, {{"Authorization", "Bearer " + t.key}});
  return {"append, BVH, delete with key B: " + did, ok};
}

Outcome SmallerItems(const Target& t) {
  struct Case {
    std::string request;
    int status;
    bool half_close = false;
  };
  const Case cases[] = {
      {"GET /healthz HTTP/1.0\r\n\r\n", 200, true},
      {"POST /v1/estimate HTTP/1.1\r\nContent-Length: -1\r\n\r\n", 400},
      {"BREW /healthz HTTP/1.1\r\n\r\n", 501},
      {"GET /" + std::string(9000, 'a') + " HTTP/1.1\r\n\r\n", 414},
      {"GET /v1/models HTTP/1.1\r\nAuthorization: bearer " + t.key + "\r\n\r\n", 200},
      {"POST /v1/estimate HTTP/1.1\r\nContent-Length: 50000000\r\nExpect: 100-continue\r\n\r\n", 413},
  };
  std::string did;
  bool ok = true;
  for (const Case& c : cases) {
    Raw client(t.port, kAttacker);
    client.Send(c.request);
    if (c.half_close) client.HalfClose();
    const RawReply r = client.Read();
    did += (did.empty() ? "" : " ") + std::to_string(r.status);
    ok = ok && r.status == c.status;
  }
  return {"half-close 1.0, CL -1, BREW, 9000-byte URI, 'bearer', Expect 50 MB: " + did + " (200 400 501 414 200 413)", ok};
}

Outcome RejectedLargeRequests(const Target& t) {
  const double before = ProcStatusMb(t.pid, "VmRSS:");
  const std::string body = "{\"frames\": [" + std::string((8 << 20) - 64, ' ') + "{}], \"junk\": [1";
  const int requests = t.Scale(54, 20);
  for (int i = 0; i < requests; ++i) {
    Raw client(t.port, kAttacker);
    client.Send(Post("/v1/estimate", body, t.Auth()));
    client.Read(milliseconds(30000));
  }
  char text[128];
  std::snprintf(text, sizeof text, "%d rejected 8 MiB requests: RSS %.0f MB -> %.0f MB", requests, before,
                ProcStatusMb(t.pid, "VmRSS:"));
  return {text, ProcStatusMb(t.pid, "VmRSS:") - before < 256};
}

// SIGTERM while slow clients trickle bytes and ZeroMQ requests are queued.
Outcome Sigterm(const Target& t) {
  std::atomic<bool> done{false};
  std::vector<std::thread> slow;
  for (int i = 0; i < 6; ++i) {
    slow.emplace_back([&] {
      Raw attacker(t.port, kAttacker);
      for (int at = 0; !done && attacker.Send(at == 0 ? "GET /healthz HTTP/1.1\r\n" : "X"); ++at) {
        std::this_thread::sleep_for(milliseconds(200));
      }
    });
  }
  Zmq z(t.zmq);
  const std::string estimate = json{{"op", "estimate"}, {"key", t.key}, {"width", 1920}, {"height", 1080},
                                    {"frames", Frames(8)}}.dump();
  const int queued = t.Scale(3000, 1000);
  for (int i = 0; i < queued; ++i) z.Send(estimate);
  std::this_thread::sleep_for(milliseconds(500));
  const auto start = Clock::now();
  kill(std::stoi(t.pid), SIGTERM);
  int answered = 0, shutting_down = 0;
  for (; answered < queued; ++answered) {
    const json reply = z.Receive();
    if (reply.is_null() || reply.is_discarded()) break;
    shutting_down += ErrorCode(reply) == "shutting_down";
  }
  // The process is gone (or a zombie its parent has not reaped) once its state is Z or it has no status.
  auto exited = [&] {
    std::ifstream stat("/proc/" + t.pid + "/stat");
    std::string pid, name, state;
    return !(stat >> pid >> name >> state) || state == "Z";
  };
  while (!exited() && Seconds(start) < 30) std::this_thread::sleep_for(milliseconds(20));
  const double seconds = Seconds(start);
  done = true;
  for (std::thread& s : slow) s.join();
  char text[160];
  std::snprintf(text, sizeof text, "exited %.1f s after SIGTERM; %d/%d queued ZeroMQ requests answered, %d shutting_down",
                seconds, answered, queued, shutting_down);
  return {text, exited() && seconds < 5 && answered == queued};
}

}  // namespace

int main(int argc, char** argv) {
  mocapnet::tools::Args args("mocapnet-abuse --http PORT --zmq ENDPOINT --pid PID --key KEY --other-key KEY [--short]",
                             "Runs the attacks of issue 25 against a mocapnet-server on loopback (scripts/abuse.sh).");
  args.Option("--http", 1, "", "the server's HTTP port on 127.0.0.1")
      .Option("--zmq", 1, "", "the server's ZeroMQ endpoint")
      .Option("--pid", 1, "", "the server's process id (memory from /proc; SIGTERM at the end)")
      .Option("--key", 1, "", "an API key of the server")
      .Option("--other-key", 1, "", "another API key of the server")
      .Option("--short", 0, "", "smaller volumes and durations (CI)");
  if (int code = args.ParseOrExit("mocapnet-abuse", std::vector<std::string>(argv + 1, argv + argc)); code >= 0) {
    return code;
  }
  Target t;
  t.port = std::atoi(args.Get("--http").c_str());
  t.zmq = args.Get("--zmq");
  t.pid = args.Get("--pid");
  t.key = args.Get("--key");
  t.other_key = args.Get("--other-key");
  t.short_run = args.Has("--short");
  if (t.port <= 0 || t.zmq.empty() || t.pid.empty() || t.key.empty() || t.other_key.empty()) {
    std::fprintf(stderr, "mocapnet-abuse: --http, --zmq, --pid, --key and --other-key are needed\n");
    return 2;
  }
  signal(SIGPIPE, SIG_IGN);
  const std::pair<const char*, std::function<Outcome(const Target&)>> attacks[] = {
      {"1 format nested 60,000 deep", DeepNesting},
      {"2 chunked body past the limit", ChunkedBody},
      {"3 POST streaming without a length", NoLength},
      {"4 header flood", HeaderFlood},
      {"5 8 MiB of empty frames, at once", EmptyFrames},
      {"6 slowloris, 70 connections", Slowloris},
      {"10 pipelining", Pipelining},
      {"9 ZeroMQ 7.3 MB requests queued", ZmqQueuedBytes},
      {"8 ZeroMQ replies nobody reads", ZmqUnreadReplies},
      {"11 key B on key A's session", OtherKeysSession},
      {"smaller items", SmallerItems},
      {"malloc_trim: rejected large requests", RejectedLargeRequests},
      {"7 SIGTERM while clients trickle, ZeroMQ queued", Sigterm},
  };
  int failed = 0;
  std::printf("| attack | what the server did | as promised | normal client within 1 s | seconds |\n|---|---|---|---|---|\n");
  for (const auto& [name, attack] : attacks) {
    const auto start = Clock::now();
    const bool last = std::string_view(name).starts_with("7 ");  // the server is gone after it
    NormalClient normal(t.port);
    const Outcome outcome = attack(t);
    bool served = true;
    const std::string probes = last ? "(server stopping)" : normal.Summary(&served);
    normal.Stop();
    failed += !outcome.ok || !served;
    std::printf("| %s | %s | %s | %s%s | %.1f |\n", name, outcome.did.c_str(), outcome.ok ? "yes" : "NO",
                last ? "" : (served ? "yes: " : "NO: "), probes.c_str(), Seconds(start));
    std::fflush(stdout);
  }
  return failed ? 1 : 0;
}
