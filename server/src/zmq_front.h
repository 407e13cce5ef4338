// ZmqFront: the ZeroMQ face of the Service.
//
// One ROUTER socket; each request is one message part holding a JSON object
// {"op": ..., "id": ..., "key": ..., fields...} (proto/zmq.md), sent by a DEALER (parts:
// [request]) or a REQ socket (parts: ["", request]). The reply goes back to
// the same peer with the same envelope: the Service's JSON reply plus "id"
// (echoed, so a DEALER can pipeline many requests and match the replies)
// and "status" (the HTTP status the same request would get). Replies to
// pipelined requests may come back in any order; a session's frames are
// still applied in order when the appends carry "first_frame".
//
// Threads: one I/O thread owns the ROUTER socket (ZeroMQ sockets are not
// thread-safe) and hands requests to a pool of workers; workers send their
// replies back to the I/O thread over an inproc socket of their own.
//
// Thread safety: Bind(), then Run() on one thread; Stop() from any thread
// makes Run() stop reading requests, wait for the ones in flight, send their
// replies and return.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "log.h"
#include "metrics.h"
#include "service.h"

namespace mocapnet::server {

class ZmqFront {
 public:
  static constexpr size_t kMaxQueuedRequests = 4096;  // beyond: refused with 503 at once

  ZmqFront(Service* service, Metrics* metrics, Logger* log);
  ~ZmqFront();

  // Binds the endpoint ("tcp://HOST:PORT", port 0: a free one).
  Status Bind(const std::string& endpoint);
  void Run();
  void Stop() { stopping_ = true; }
  std::string endpoint() const { return endpoint_; }

  // The reply to one request message (exposed for tests of the message layer).
  // `address` is the peer's (per-client limits when there are no API keys).
  std::string Handle(const std::string& payload, const std::string& address, std::string* route, int* status,
                     std::string* error_code);

 private:
  struct Job {
    std::vector<zmq::message_t> envelope;
    std::string payload;
    std::string address;
  };

  void WorkerLoop(int index);
  void Accept(std::vector<zmq::message_t> parts);
  void SendReply(std::vector<zmq::message_t>& envelope, const std::string& reply);

  Service* const service_;
  Metrics* const metrics_;
  Logger* const log_;
  zmq::context_t context_;
  zmq::socket_t front_, replies_;
  std::string endpoint_, replies_endpoint_;

  std::mutex mutex_;
  std::condition_variable work_ready_;
  std::deque<Job> jobs_;
  bool workers_stop_ = false;
  int in_flight_ = 0;  // accepted, reply not sent yet (I/O thread only)
  std::atomic<bool> stopping_{false};
  std::vector<std::thread> workers_;
};

}  // namespace mocapnet::server
