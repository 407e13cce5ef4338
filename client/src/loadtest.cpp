#include "mocapnet/client/loadtest.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <thread>

namespace mocapnet::client {

namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;
constexpr int kDistinctBodies = 64;  // requests cycle through this many frame windows

// The serialized "frames" arrays the requests cycle through.
std::vector<std::string> FrameWindows(const LoadTestOptions& o) {
  std::vector<std::string> out;
  const size_t n = o.frames.size(), k = static_cast<size_t>(o.frames_per_request);
  for (size_t j = 0; j < kDistinctBodies && (j == 0 || j * k < std::max(n, k)); ++j) {
    std::vector<SentFrame> window;
    for (size_t i = 0; i < k; ++i) window.push_back(o.frames[(j * k + i) % n]);
    out.push_back(FramesJson(window).dump());
  }
  return out;
}

std::string EstimateBody(const LoadTestOptions& o, const std::string& frames) {
  return "{\"width\":" + std::to_string(o.width) + ",\"height\":" + std::to_string(o.height) +
         (o.lambda ? ",\"lambda\":" + json(*o.lambda).dump() : "") +
         (o.camera ? ",\"camera\":" + CameraJson(*o.camera).dump() : "") + ",\"frames\":" + frames + "}";
}

// Start line for every worker: none starts the clock before all are set up.
class StartGate {
 public:
  explicit StartGate(int workers) : waiting_(workers) {}
  // Reports this worker's setup; returns whether the test runs.
  bool Arrive(const Status& setup) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!setup.ok() && failure_.ok()) failure_ = setup;
    if (--waiting_ == 0) {
      start_ = Clock::now();
      open_.notify_all();
    }
    open_.wait(lock, [&] { return waiting_ == 0; });
    return failure_.ok();
  }
  Clock::time_point start() const { return start_; }
  Status failure() const { return failure_; }

 private:
  std::mutex mutex_;
  std::condition_variable open_;
  int waiting_;
  Status failure_;
  Clock::time_point start_;
};

struct WorkerResult {
  std::vector<double> latencies_ms;
  std::map<std::string, std::int64_t> errors;
  std::int64_t requests = 0, frames = 0;
  Clock::time_point last_reply;
};

class Worker {
 public:
  Worker(const LoadTestOptions& o, const std::vector<std::string>& windows) : o_(o), windows_(windows) {}

  Status SetUp() {
    Result<std::unique_ptr<Connection>> c = Connection::Open(o_.endpoint, o_.client);
    if (!c.ok()) return c.status();
    connection_ = std::move(*c);
    if (o_.sessions) MOCAPNET_RETURN_IF_ERROR(Reopen());
    return connection_->CallOk(Next(0), "warm-up request").status();
  }

  // Sends requests while `claim` hands out numbers below the bound and time is left.
  void Run(std::atomic<std::int64_t>* claim, Clock::time_point deadline, WorkerResult* out) {
    while (true) {
      const std::int64_t n = claim->fetch_add(1);
      if ((o_.requests && n >= *o_.requests) || Clock::now() >= deadline) break;
      if (o_.sessions && session_frames_ + o_.frames_per_request > max_frames_ && !Reopen().ok()) {
        ++out->errors["session_reopen_failed"];
        break;
      }
      const Request request = Next(n + 1);
      const auto sent = Clock::now();
      const Exchange e = connection_->Call(request);
      out->last_reply = Clock::now();
      ++out->requests;
      if (e.delivered() && e.reply.ok()) {
        out->latencies_ms.push_back(std::chrono::duration<double, std::milli>(out->last_reply - sent).count());
        out->frames += o_.frames_per_request;
      } else {
        ++out->errors[e.Kind()];
      }
    }
    if (o_.sessions) CloseSession(*connection_, session_).IgnoreError();  // best effort: else it expires
  }

 private:
  Status Reopen() {
    if (!session_.empty()) CloseSession(*connection_, session_).IgnoreError();  // best effort: else it expires
    SessionSettings s{.width = o_.width, .height = o_.height, .fps = 30.0, .lambda = o_.lambda};
    s.camera = o_.camera;
    Result<Reply> r = connection_->CallOk(OpenSessionRequest(s), "opening a session");
    if (!r.ok()) return r.status();
    session_ = r->body.value("session", "");
    max_frames_ = r->body.value("max_frames", 0);
    session_frames_ = 0;
    return session_.empty() ? Status::Corrupt("opening a session: the reply names no session") : Status::Ok();
  }

  // The n-th request of this worker.
  Request Next(std::int64_t n) {
    const std::string& frames = windows_[n % windows_.size()];
    Request r;
    if (o_.sessions) {
      r.op = "session.append";
      r.session = session_;
      r.numbered = true;
      r.body = "{\"first_frame\":" + std::to_string(session_frames_) + ",\"frames\":" + frames + "}";
      session_frames_ += o_.frames_per_request;
      return r;
    }
    r.op = "estimate";
    r.body = EstimateBody(o_, frames);
    return r;
  }

  const LoadTestOptions& o_;
  const std::vector<std::string>& windows_;
  std::unique_ptr<Connection> connection_;
  std::string session_;
  int max_frames_ = 0, session_frames_ = 0;
};

Status Validate(const LoadTestOptions& o) {
  if (o.concurrency < 1 || o.concurrency > 4096) return Status::InvalidArgument("concurrency must be 1..4096");
  if (!o.requests && !o.duration) return Status::InvalidArgument("give a request count or a duration (or both)");
  if ((o.requests && *o.requests < 1) || (o.duration && o.duration->count() < 1)) {
    return Status::InvalidArgument("the request count and the duration must be positive");
  }
  if (o.frames_per_request < 1) return Status::InvalidArgument("frames per request must be at least 1");
  if (o.frames.empty()) return Status::InvalidArgument("no frames to send");
  return Status::Ok();
}

std::string Fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

}  // namespace

LatencySummary Summarize(std::vector<double>& ms) {
  if (ms.empty()) return {};
  std::sort(ms.begin(), ms.end());
  const auto rank = [&](double p) { return ms[std::max<size_t>(1, std::ceil(p / 100.0 * ms.size())) - 1]; };
  return {ms.front(), rank(50), rank(90), rank(99), ms.back()};
}

Result<LoadTestReport> RunLoadTest(const LoadTestOptions& options) {
  MOCAPNET_RETURN_IF_ERROR(Validate(options));
  const std::vector<std::string> windows = FrameWindows(options);
  StartGate gate(options.concurrency);
  std::atomic<std::int64_t> claim{0};
  std::vector<WorkerResult> results(options.concurrency);
  std::vector<std::thread> threads;
  std::mutex connecting;  // workers connect one at a time: a burst would overflow a small listen queue
  for (int w = 0; w < options.concurrency; ++w) {
    threads.emplace_back([&, w] {
      Worker worker(options, windows);
      Status setup;
      {
        std::lock_guard<std::mutex> one_at_a_time(connecting);
        setup = worker.SetUp();
      }
      if (!gate.Arrive(setup)) return;
      const auto deadline = options.duration ? gate.start() + *options.duration : Clock::time_point::max();
      results[w].last_reply = gate.start();
      worker.Run(&claim, deadline, &results[w]);
    });
  }
  for (std::thread& t : threads) t.join();
  if (!gate.failure().ok()) return gate.failure();

  LoadTestReport report;
  std::vector<double> latencies;
  Clock::time_point last = gate.start();
  for (WorkerResult& r : results) {
    report.requests += r.requests;
    report.frames += r.frames;
    latencies.insert(latencies.end(), r.latencies_ms.begin(), r.latencies_ms.end());
    for (const auto& [kind, count] : r.errors) report.errors[kind] += count;
    last = std::max(last, r.last_reply);
  }
  report.succeeded = static_cast<std::int64_t>(latencies.size());
  report.seconds = std::chrono::duration<double>(last - gate.start()).count();
  report.latency = Summarize(latencies);
  return report;
}

std::string FirstEstimateBody(const LoadTestOptions& options) {
  return options.frames.empty() ? "" : EstimateBody(options, FrameWindows(options)[0]);
}

std::string FormatReport(const LoadTestOptions& o, const LoadTestReport& r) {
  const LatencySummary& l = r.latency;
  std::string errors;
  for (const auto& [kind, count] : r.errors) errors += (errors.empty() ? "" : ", ") + kind + " " + std::to_string(count);
  return "loadtest " + o.endpoint.url + " (" + ProtocolName(o.endpoint.protocol) + "), " +
         (o.sessions ? "session appends" : "estimate") + ", concurrency " + std::to_string(o.concurrency) + ", " +
         std::to_string(o.frames_per_request) + " frame(s)/request, lambda " +
         (o.lambda ? Fixed(*o.lambda, 1) : std::string("default")) + "\n" +
         "  requests:   " + std::to_string(r.requests) + " sent, " + std::to_string(r.succeeded) + " ok, " +
         std::to_string(r.requests - r.succeeded) + " failed in " + Fixed(r.seconds, 3) + " s\n" +
         "  throughput: " + Fixed(r.requests_per_second(), 1) + " requests/s, " + Fixed(r.frames_per_second(), 1) +
         " frames/s\n" + "  latency ms: min " + Fixed(l.min, 3) + "  p50 " + Fixed(l.p50, 3) + "  p90 " +
         Fixed(l.p90, 3) + "  p99 " + Fixed(l.p99, 3) + "  max " + Fixed(l.max, 3) + "\n" +
         "  errors:     " + (errors.empty() ? "none" : errors) + "\n";
}

json ReportJson(const LoadTestOptions& o, const LoadTestReport& r) {
  const LatencySummary& l = r.latency;
  return {{"server", o.endpoint.url},
          {"protocol", ProtocolName(o.endpoint.protocol)},
          {"operation", o.sessions ? "session.append" : "estimate"},
          {"concurrency", o.concurrency},
          {"frames_per_request", o.frames_per_request},
          {"lambda", o.lambda ? json(*o.lambda) : json(nullptr)},
          {"requests", r.requests},
          {"succeeded", r.succeeded},
          {"frames", r.frames},
          {"seconds", r.seconds},
          {"requests_per_second", r.requests_per_second()},
          {"frames_per_second", r.frames_per_second()},
          {"latency_ms", {{"min", l.min}, {"p50", l.p50}, {"p90", l.p90}, {"p99", l.p99}, {"max", l.max}}},
          {"errors", r.errors}};
}

}  // namespace mocapnet::client
