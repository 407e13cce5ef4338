// mocapnet-server: the estimator as a network service.
//
// A Server loads every model under a models folder (lambda-<L>/
// directories), then serves the same operations over HTTP/JSON
// (cpp-httplib, a pool of worker threads) and ZeroMQ (a ROUTER socket, JSON
// messages, a pool of worker threads): estimate frames, streaming sessions
// that return a complete BVH, the loaded models, the skeleton, health and
// Prometheus metrics. Requests for the same lambda arriving together are
// batched into one forward pass. The protocols are documented in
// proto/openapi.yaml and proto/zmq.md; the defaults of every option below
// are the server's documented defaults (mocapnet-server --help).
//
// Thread safety: Start() and Stop() from one controlling thread; the
// serving threads are the server's own.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdio>
#include <sched.h>
#include <memory>
#include <string>
#include <thread>

#include "mocapnet/mlp_bank.h"
#include "mocapnet/status.h"

namespace mocapnet::server {

// One per core this process may run on (its CPU affinity, as `taskset` sets
// it: more forward passes than cores only share them), at least 1.
// Inline: tools that only read ServerOptions' defaults need not link the server.
inline int DefaultComputeThreads() {
  cpu_set_t cpus;
  if (sched_getaffinity(0, sizeof cpus, &cpus) == 0) return std::max(1, CPU_COUNT(&cpus));
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

struct BatchingOptions {
  bool enabled = true;
  int max_batch_frames = 64;  // frames per forward pass, at most (a larger request runs alone)
  int max_wait_us = 0;        // how long a batch waits for more requests after its oldest arrived (0: the batch follows the queue)
  // Whether a worker that finds fewer frames waiting than half of the recent
  // load waits for them, for at most the last batch's compute time
  // (server/src/batcher.h, "Pacing").
  bool pacing = true;
  int workers = DefaultComputeThreads();  // threads running forward passes, per lambda
};

// With a shared session store (ServerOptions::session_store redis://...),
// max_sessions and max_per_client count every replica's sessions together
// (a replica also caches at most max_sessions), and idle_timeout is the TTL
// of the sessions' keys in Redis.
struct SessionLimits {
  int max_sessions = 64;                     // open at once
  int max_per_client = 16;                   // open at once by one client (API key, or address without keys)
  int max_frames = 18000;                    // per session: 10 minutes at 30 fps
  std::chrono::seconds idle_timeout{300};    // a session without requests for this long is closed
};

// Optional API keys and per-client request rates (server/src/access.h).
struct AccessOptions {
  std::string keys_file;       // one key per line; '#' starts a comment
  std::string keys;            // keys separated by commas or spaces
  double rate_per_second = 0;  // requests per second per client; 0: no limit
  int burst = 20;              // requests a client may send at once before the rate applies
};

// The server's log: one line per event (info: a handful per session, debug: per request).
struct LogOptions {
  std::string level = "info";  // debug, info, warn, error or off
  bool json = false;           // one JSON object per line instead of text
  std::FILE* out = stderr;     // where the lines go (not closed by the server)
};

struct ServerOptions {
  std::string models_dir;                   // folder of lambda-<L>/ model directories
  WeightKind weights = kServingWeights;     // how the loaded networks hold their weights (mlp_bank.h)
  std::string http = "127.0.0.1:8080";      // HOST:PORT; port 0 picks a free one; empty disables HTTP
  std::string zmq = "tcp://127.0.0.1:5555"; // ZeroMQ endpoint; port 0 picks a free one; empty disables
  int http_threads = 64;                    // HTTP connections served at once
  int zmq_threads = 16;                     // ZeroMQ requests handled at once
  size_t max_body_bytes = 8 << 20;          // HTTP body / ZeroMQ message
  size_t max_request_bytes = 64 << 20;      // bodies and queued ZeroMQ messages held at once, all clients (>= max_body_bytes)
  int max_frames_per_request = 1024;
  std::chrono::milliseconds reorder_wait{2000};  // how long a numbered append waits for earlier ones
  int http_read_timeout_s = 10;             // an HTTP request's head and body must arrive within this of its first byte
  size_t max_unread_zmq_bytes = 256 << 20;  // ZeroMQ replies sent and not yet read by their peers, all peers (one peer: an eighth)
  int max_connections_per_client = 16;      // HTTP connections one address holds open at once (a stream of depth 8 uses 9)
  bool trust_forwarded_for = false;         // behind a proxy: the client is X-Forwarded-For's first address
  int max_event_streams = 16;               // GET /v1/sessions/{id}/events streams open at once, all clients; at
                                            // most http_threads / 2 whatever this says (each holds an HTTP thread)
  std::string viewer = "auto";              // GET /viewer: "on", "off", or "auto" (on when `http` is a loopback address)
  std::string viewer_dir;                   // the built viewer's files (index.html, ...); mocapnet-server: beside the binary
  // Where sessions live: "memory" (this process), or "redis://HOST:PORT[/DB]",
  // a Redis shared by every replica, so any replica continues any session.
  std::string session_store = "memory";
  BatchingOptions batching;
  SessionLimits sessions;
  AccessOptions access;
  LogOptions log;
};

class Service;
class Metrics;
class HttpFront;
class ZmqFront;

class Server {
 public:
  // Loads the models, binds the sockets and starts serving. Errors: an
  // unknown log level, no model found, a model that fails to load, an
  // address that cannot be bound.
  static Result<std::unique_ptr<Server>> Start(const ServerOptions& options);
  ~Server();

  // Graceful stop: refuse new connections and messages, finish every request
  // in flight, close the sockets. Idempotent.
  void Stop();
  // The step before Stop() when a load balancer must notice first: /readyz
  // answers 503 and new sessions are refused (503), everything else is
  // still served.
  void Drain();

  int http_port() const;             // the bound port (0 if HTTP is disabled)
  std::string zmq_endpoint() const;  // the bound endpoint ("" if ZeroMQ is disabled)

 private:
  Server() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mocapnet::server
