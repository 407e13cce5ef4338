// Load testing a mocapnet-server: `concurrency` workers, each with its own
// Connection (an HTTP keep-alive connection or a DEALER socket), send
// requests back to back until `requests` were sent or `duration` passed,
// whichever comes first; a request in flight at the deadline finishes
// (bounded by the client timeout).
//
// A request is an estimate of `frames_per_request` frames, or with
// `sessions` a numbered append of that many frames to the worker's own
// session (opened before the clock starts; a full session is closed and a
// new one opened, off the clock). The frames cycle through `frames`. Each
// worker makes one untimed request first (the connection is set up; the
// workers connect one at a time, since a burst of connects can overflow
// the server's listen queue), then the clock starts. Latency is per request, send to reply; errors are
// counted by Exchange::Kind() ("timeout", "503 server_busy", ...).
//
// Thread safety: RunLoadTest blocks its caller and runs its own threads.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mocapnet/client/connection.h"
#include "mocapnet/client/session.h"

namespace mocapnet::client {

struct LoadTestOptions {
  Endpoint endpoint;
  ClientOptions client;
  int concurrency = 1;
  std::optional<std::int64_t> requests;   // at least one of requests and duration
  std::optional<std::chrono::milliseconds> duration;
  int frames_per_request = 1;
  int width = 1920, height = 1080;
  std::optional<double> lambda;
  std::optional<Camera> camera;  // sent as "camera" (estimates and sessions); the server's default lens when absent
  bool sessions = false;
  std::vector<SentFrame> frames;  // cycled; must not be empty
};

struct LatencySummary {
  double min = 0, p50 = 0, p90 = 0, p99 = 0, max = 0;  // ms
};
// Nearest-rank percentiles of `ms` (sorted in place); zeros when empty.
LatencySummary Summarize(std::vector<double>& ms);

struct LoadTestReport {
  std::int64_t requests = 0;   // sent on the clock
  std::int64_t succeeded = 0;
  std::int64_t frames = 0;     // in succeeded requests
  double seconds = 0;          // from the clock's start to the last reply
  LatencySummary latency;      // of succeeded requests
  std::map<std::string, std::int64_t> errors;  // by Exchange::Kind()

  double requests_per_second() const { return seconds > 0 ? succeeded / seconds : 0; }
  double frames_per_second() const { return seconds > 0 ? frames / seconds : 0; }
};

// Errors: invalid options, or the server cannot be reached or refuses the
// warm-up request (then no load was sent).
Result<LoadTestReport> RunLoadTest(const LoadTestOptions& options);

// The body of the first estimate request RunLoadTest sends, for running the
// same load with another tool (wrk).
std::string FirstEstimateBody(const LoadTestOptions& options);

std::string FormatReport(const LoadTestOptions& options, const LoadTestReport& report);  // lines for people
nlohmann::json ReportJson(const LoadTestOptions& options, const LoadTestReport& report);  // for scripts

}  // namespace mocapnet::client
