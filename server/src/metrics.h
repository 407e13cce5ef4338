// Service metrics in the Prometheus text format (version 0.0.4).
//
//   mocapnet_requests_total{protocol,route,code}           counter
//   mocapnet_request_errors_total{protocol,route,error}    counter (error = the JSON error code)
//   mocapnet_request_duration_seconds{protocol,route}      histogram
//   mocapnet_batch_frames{lambda}                          histogram: frames per forward pass
//   mocapnet_frames_estimated_total{lambda}                counter
//   mocapnet_sessions_open                                 gauge
//   mocapnet_sessions_opened_total, _expired_total         counters
//   mocapnet_session_store_seconds{op}                     histogram: Redis round trips (redis_store.h)
//   mocapnet_session_store_errors_total{op}                counter: failed ones
//   mocapnet_session_replayed_frames_total                 counter: frames replayed from the store
// Routes are templates ("/v1/sessions/{id}/frames"), never raw paths, so the
// number of series stays bounded whatever clients send.
//
// Thread safety: every method may be called from any thread.
#pragma once

#include <array>
#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

namespace mocapnet::server {

class Histogram {
 public:
  explicit Histogram(std::vector<double> upper_bounds);
  void Observe(double value);
  // The _bucket, _sum and _count lines for `name` with `labels` ("a=\"b\"").
  void Format(const std::string& name, const std::string& labels, std::string* out) const;

 private:
  std::vector<double> bounds_;
  std::vector<unsigned long long> counts_;  // per bound, not cumulative; last: +Inf
  double sum_ = 0;
  unsigned long long count_ = 0;
};

class Metrics {
 public:
  void CountRequest(std::string_view protocol, std::string_view route, int status, double seconds);
  void CountError(std::string_view protocol, std::string_view route, std::string_view error);
  void CountBatch(double lambda, int frames);
  void CountSessionOpened() { ++sessions_opened_; }
  void CountSessionsExpired(int n) { sessions_expired_ += n; }
  void SetOpenSessions(int n) { sessions_open_ = n; }
  // One operation of the shared session store (op: create, load, touch, ...).
  void ObserveStore(std::string_view op, double seconds, bool ok);
  void CountReplayed(int frames) { replayed_frames_ += frames; }

  std::string Prometheus() const;

 private:
  using RouteKey = std::tuple<std::string, std::string>;              // protocol, route
  using CodeKey = std::tuple<std::string, std::string, std::string>;  // protocol, route, code / error
  mutable std::mutex mutex_;
  std::map<CodeKey, unsigned long long> requests_, errors_;
  std::map<RouteKey, Histogram> durations_;
  std::map<std::string, Histogram> batches_;  // by lambda
  std::map<std::string, unsigned long long> frames_;
  std::map<std::string, Histogram> store_;                      // by op
  std::map<std::string, unsigned long long> store_errors_;     // by op
  std::atomic<long long> sessions_opened_{0}, sessions_expired_{0}, sessions_open_{0},
      replayed_frames_{0};
};

// "1.0": how lambdas appear in labels, paths and messages.
std::string LambdaLabel(double lambda);

}  // namespace mocapnet::server
