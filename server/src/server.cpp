#include "mocapnet/server/server.h"

#include <algorithm>
#include <condition_variable>
#include <filesystem>
#include <thread>

#include "http_front.h"
#include "log.h"
#include "metrics.h"
#include "redis_store.h"
#include "service.h"
#include "thread_name.h"
#include "zmq_front.h"

namespace mocapnet::server {

namespace {

namespace fs = std::filesystem;

// Every lambda-<L>/ directory with a manifest under `dir`, loaded.
Result<std::vector<std::shared_ptr<const PoseModel>>> LoadModels(const std::string& dir, WeightKind weights,
                                                                  Logger* log) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return Status::NotFound("models folder " + dir + ": no such directory");
  std::vector<std::string> found;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    if (e.path().filename().string().starts_with("lambda-") && fs::exists(e.path() / "manifest.json")) {
      found.push_back(e.path().string());
    }
  }
  std::sort(found.begin(), found.end());
  if (found.empty()) return Status::NotFound("models folder " + dir + ": no lambda-<L>/manifest.json");
  std::vector<std::shared_ptr<const PoseModel>> models;
  for (const std::string& path : found) {
    Result<std::shared_ptr<const PoseModel>> model = PoseModel::Load(path, weights);
    if (!model.ok()) return model.status();
    for (const auto& m : models) {
      if (m->lambda() == (*model)->lambda()) {
        return Status::InvalidArgument(path + ": a second model for lambda " + LambdaLabel(m->lambda()));
      }
    }
    log->Log(LogLevel::kInfo, "model_loaded",
             {{"lambda", LambdaLabel((*model)->lambda())}, {"path", path}, {"parameters", (*model)->ParameterCount()},
              {"weights", std::string(WeightKindName(weights))}});
    models.push_back(*model);
  }
  return models;
}

// The refinement's channel limits, if the models folder has them (a file
// that is there but unreadable is an error, not a silent "no refinement").
Result<std::optional<ChannelLimits>> LoadLimits(const std::string& dir, Logger* log) {
  const std::string path = dir + "/channel-limits.json";
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    log->Log(LogLevel::kWarn, "refine_unavailable", {{"missing", path}});
    return std::optional<ChannelLimits>();
  }
  Result<ChannelLimits> limits = ReadChannelLimits(path);
  if (!limits.ok()) return limits.status();
  return std::optional<ChannelLimits>(*limits);
}

}  // namespace

struct Server::Impl {
  std::unique_ptr<Logger> log;
  Metrics metrics;
  std::unique_ptr<Service> service;
  std::unique_ptr<HttpFront> http;
  std::unique_ptr<ZmqFront> zmq;
  std::thread http_thread, zmq_thread, reaper_thread;
  std::mutex mutex;
  std::condition_variable stop_reaper;
  bool stopping = false;

  void ReaperLoop() {
    std::unique_lock<std::mutex> lock(mutex);
    while (!stop_reaper.wait_for(lock, std::chrono::seconds(1), [&] { return stopping; })) {
      lock.unlock();
      service->ExpireIdleSessions();
      lock.lock();
    }
  }
};

Result<std::unique_ptr<Server>> Server::Start(const ServerOptions& options) {
  if (options.http.empty() && options.zmq.empty()) {
    return Status::InvalidArgument("neither HTTP nor ZeroMQ is enabled");
  }
  Result<LogLevel> level = ParseLogLevel(options.log.level);
  if (!level.ok()) return level.status();
  auto owned_log = std::make_unique<Logger>(*level, options.log.json, options.log.out);
  Logger* log = owned_log.get();
  if (options.session_store != "memory") {
    // Only the address: an unreachable store is not fatal (503 and /readyz
    // not ready until it answers).
    Result<RedisAddress> store = ParseRedisUrl(options.session_store);
    if (!store.ok()) return store.status();
  }
  Result<AccessControl> access = AccessControl::Create(options.access);
  if (!access.ok()) return access.status();
  Result<std::vector<std::shared_ptr<const PoseModel>>> models = LoadModels(options.models_dir, options.weights, log);
  if (!models.ok()) return models.status();
  Result<std::optional<ChannelLimits>> limits = LoadLimits(options.models_dir, log);
  if (!limits.ok()) return limits.status();

  std::unique_ptr<Server> server(new Server());
  server->impl_ = std::make_unique<Impl>();
  Impl& s = *server->impl_;
  s.log = std::move(owned_log);
  s.service =
      std::make_unique<Service>(std::move(*models), std::move(*access), options, &s.metrics, log, std::move(*limits));
  if (!options.http.empty()) {
    s.http = std::make_unique<HttpFront>(s.service.get(), &s.metrics, log);
    MOCAPNET_RETURN_IF_ERROR(s.http->Bind(options.http));
  }
  if (!options.zmq.empty()) {
    s.zmq = std::make_unique<ZmqFront>(s.service.get(), &s.metrics, log);
    MOCAPNET_RETURN_IF_ERROR(s.zmq->Bind(options.zmq));
  }
  if (s.http) {
    s.http_thread = std::thread([&s] {
      NameThisThread("mn-http-accept");
      s.http->Run();
    });
    s.http->WaitUntilRunning();
  }
  if (s.zmq) {
    s.zmq_thread = std::thread([&s] {
      NameThisThread("mn-zmq-io");
      s.zmq->Run();
    });
  }
  s.reaper_thread = std::thread([&s] {
    NameThisThread("mn-reaper");
    s.ReaperLoop();
  });
  log->Log(LogLevel::kInfo, "listening",
           {{"http", s.http ? options.http.substr(0, options.http.rfind(':')) + ":" + std::to_string(s.http->port()) : ""},
            {"zmq", s.zmq ? s.zmq->endpoint() : ""},
            {"http_threads", options.http_threads},
            {"zmq_threads", options.zmq_threads},
            {"batching", options.batching.enabled},
            {"max_batch_frames", options.batching.max_batch_frames},
            {"max_wait_us", options.batching.max_wait_us},
            {"api_keys", !options.access.keys_file.empty() || !options.access.keys.empty()},
            {"rate_limit", options.access.rate_per_second},
            {"session_store", options.session_store}});
  return server;
}

Server::~Server() { Stop(); }

void Server::Stop() {
  if (!impl_) return;
  Impl& s = *impl_;
  {
    std::lock_guard<std::mutex> lock(s.mutex);
    if (s.stopping) return;
    s.stopping = true;
  }
  s.log->Log(LogLevel::kInfo, "stopping");
  s.service->BeginShutdown();
  if (s.http) s.http->Stop();
  if (s.zmq) s.zmq->Stop();
  if (s.http_thread.joinable()) s.http_thread.join();
  if (s.zmq_thread.joinable()) s.zmq_thread.join();
  s.stop_reaper.notify_all();
  if (s.reaper_thread.joinable()) s.reaper_thread.join();
  s.log->Log(LogLevel::kInfo, "stopped");
}

void Server::Drain() {
  impl_->log->Log(LogLevel::kInfo, "draining");
  impl_->service->BeginShutdown();
}

int Server::http_port() const { return impl_->http ? impl_->http->port() : 0; }

std::string Server::zmq_endpoint() const { return impl_->zmq ? impl_->zmq->endpoint() : ""; }

}  // namespace mocapnet::server
