#include "metrics.h"

#include <cstdio>

namespace mocapnet::server {

namespace {

const std::vector<double> kDurationBounds = {0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05,
                                             0.1,    0.2,   0.5,   1,     2,    5,    10};
const std::vector<double> kBatchBounds = {1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024};

std::string Number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", v);
  return text;
}

void Header(const char* name, const char* type, const char* help, std::string* out) {
  *out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n";
}

}  // namespace

std::string LambdaLabel(double lambda) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f", lambda);
  return text;
}

Histogram::Histogram(std::vector<double> upper_bounds)
    : bounds_(std::move(upper_bounds)), counts_(bounds_.size() + 1, 0) {}

void Histogram::Observe(double value) {
  size_t i = 0;
  while (i < bounds_.size() && value > bounds_[i]) ++i;
  ++counts_[i];
  sum_ += value;
  ++count_;
}

void Histogram::Format(const std::string& name, const std::string& labels, std::string* out) const {
  const std::string prefix = labels.empty() ? "" : labels + ",";
  unsigned long long cumulative = 0;
  for (size_t i = 0; i <= bounds_.size(); ++i) {
    cumulative += counts_[i];
    const std::string le = i < bounds_.size() ? Number(bounds_[i]) : "+Inf";
    *out += name + "_bucket{" + prefix + "le=\"" + le + "\"} " + std::to_string(cumulative) + "\n";
  }
  const std::string braces = labels.empty() ? "" : "{" + labels + "}";
  *out += name + "_sum" + braces + " " + Number(sum_) + "\n";
  *out += name + "_count" + braces + " " + std::to_string(count_) + "\n";
}

void Metrics::CountRequest(std::string_view protocol, std::string_view route, int status, double seconds) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++requests_[{std::string(protocol), std::string(route), std::to_string(status)}];
  durations_.try_emplace({std::string(protocol), std::string(route)}, kDurationBounds).first->second.Observe(seconds);
}

void Metrics::CountError(std::string_view protocol, std::string_view route, std::string_view error) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++errors_[{std::string(protocol), std::string(route), std::string(error)}];
}

void Metrics::CountBatch(double lambda, int frames) {
  const std::string label = LambdaLabel(lambda);
  std::lock_guard<std::mutex> lock(mutex_);
  batches_.try_emplace(label, kBatchBounds).first->second.Observe(frames);
  frames_[label] += frames;
}

void Metrics::ObserveStore(std::string_view op, double seconds, bool ok) {
  std::lock_guard<std::mutex> lock(mutex_);
  store_.try_emplace(std::string(op), kDurationBounds).first->second.Observe(seconds);
  if (!ok) ++store_errors_[std::string(op)];
}

std::string Metrics::Prometheus() const {
  std::string out;
  std::lock_guard<std::mutex> lock(mutex_);
  Header("mocapnet_requests_total", "counter", "Requests answered, by protocol, route and status code.", &out);
  for (const auto& [key, n] : requests_) {
    const auto& [protocol, route, code] = key;
    out += "mocapnet_requests_total{protocol=\"" + protocol + "\",route=\"" + route + "\",code=\"" + code + "\"} " +
           std::to_string(n) + "\n";
  }
  Header("mocapnet_request_errors_total", "counter", "Requests refused, by protocol, route and error code.", &out);
  for (const auto& [key, n] : errors_) {
    const auto& [protocol, route, error] = key;
    out += "mocapnet_request_errors_total{protocol=\"" + protocol + "\",route=\"" + route + "\",error=\"" + error +
           "\"} " + std::to_string(n) + "\n";
  }
  Header("mocapnet_request_duration_seconds", "histogram", "Time from a request's arrival to its reply.", &out);
  for (const auto& [key, h] : durations_) {
    const auto& [protocol, route] = key;
    h.Format("mocapnet_request_duration_seconds", "protocol=\"" + protocol + "\",route=\"" + route + "\"", &out);
  }
  Header("mocapnet_batch_frames", "histogram", "Frames per forward pass of the estimator.", &out);
  for (const auto& [lambda, h] : batches_) h.Format("mocapnet_batch_frames", "lambda=\"" + lambda + "\"", &out);
  Header("mocapnet_frames_estimated_total", "counter", "Frames run through the estimator.", &out);
  for (const auto& [lambda, n] : frames_) {
    out += "mocapnet_frames_estimated_total{lambda=\"" + lambda + "\"} " + std::to_string(n) + "\n";
  }
  Header("mocapnet_sessions_open", "gauge", "Streaming sessions open now.", &out);
  out += "mocapnet_sessions_open " + std::to_string(sessions_open_.load()) + "\n";
  Header("mocapnet_sessions_opened_total", "counter", "Streaming sessions opened.", &out);
  out += "mocapnet_sessions_opened_total " + std::to_string(sessions_opened_.load()) + "\n";
  Header("mocapnet_sessions_expired_total", "counter", "Streaming sessions closed for being idle too long.", &out);
  out += "mocapnet_sessions_expired_total " + std::to_string(sessions_expired_.load()) + "\n";
  Header("mocapnet_session_store_seconds", "histogram", "Round trips to the shared session store, by operation.", &out);
  for (const auto& [op, h] : store_) h.Format("mocapnet_session_store_seconds", "op=\"" + op + "\"", &out);
  Header("mocapnet_session_store_errors_total", "counter", "Session store operations that failed, by operation.", &out);
  for (const auto& [op, n] : store_errors_) {
    out += "mocapnet_session_store_errors_total{op=\"" + op + "\"} " + std::to_string(n) + "\n";
  }
  Header("mocapnet_session_replayed_frames_total", "counter",
         "Frames replayed from the session store to bring a session's local state up to date.", &out);
  out += "mocapnet_session_replayed_frames_total " + std::to_string(replayed_frames_.load()) + "\n";
  return out;
}

}  // namespace mocapnet::server
