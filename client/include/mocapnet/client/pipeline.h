// Pipeline: many requests in flight to one server at once.
//
// `depth` Connections, each on a thread of its own (one keep-alive HTTP
// connection or one DEALER socket each), take submitted requests in
// submission order and finish them in any order; Next() hands back each
// one's Exchange, tagged as submitted, with its latency from Submit() to the
// reply (queueing included: what a caller that cannot wait sees).
// Numbered session appends may be pipelined: the server applies them in
// order (it waits for the missing earlier ones up to its reorder wait).
//
// Thread safety: Submit(), Next() and pending() from one thread (the
// owner). The destructor lets the requests in flight finish (each is
// bounded by the connection timeouts) and drops the ones still queued.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "mocapnet/client/connection.h"

namespace mocapnet::client {

struct Completion {
  std::uint64_t tag = 0;
  Exchange exchange;
  double latency_ms = 0;
};

class Pipeline {
 public:
  static Result<std::unique_ptr<Pipeline>> Open(const Endpoint& endpoint, const ClientOptions& options, int depth);
  ~Pipeline();

  void Submit(std::uint64_t tag, Request request);
  // The next finished request, waiting at most `wait`; nullopt if none finished.
  std::optional<Completion> Next(std::chrono::milliseconds wait);
  int pending() const { return pending_; }  // submitted, not yet returned by Next()
  // Drops the requests not yet taken by a connection (they are never sent
  // and never returned by Next()); returns how many.
  int CancelQueued();

 private:
  struct Job {
    std::uint64_t tag;
    Request request;
    std::chrono::steady_clock::time_point submitted;
  };
  Pipeline() = default;
  void Work(Connection* connection);

  std::vector<std::unique_ptr<Connection>> connections_;
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable job_ready_, done_ready_;
  std::deque<Job> jobs_;
  std::deque<Completion> done_;
  bool stopping_ = false;
  int pending_ = 0;
};

}  // namespace mocapnet::client
