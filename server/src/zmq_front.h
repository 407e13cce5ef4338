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
// Bounds: a queued request's bytes are reserved in the Service's ByteBudget
// (503 server_busy when spent, as at kMaxQueuedRequests). Replies a peer has
// not read yet are counted per peer until libzmq has written them (the
// message's free callback): while a peer has an eighth of
// --max-unread-zmq-bytes or more waiting (kUnreadZmqPeerShare), or all peers
// together --max-unread-zmq-bytes, its requests are
// dropped unanswered (metric route "unread", error "reply_backlog"), so a
// peer that does not read costs the server a bounded amount, not its memory.
// One peer's requests occupy at most all workers but one at a time (the
// rest wait their turn in the queue), so other peers are still served.
//
// Thread safety: Bind(), then Run() on one thread; Stop() from any thread
// makes Run() stop reading requests, answer those queued but not started
// (and those still arriving, see kStopQuietMs) with 503 shutting_down, wait
// for the ones in flight, send their replies and return.
#pragma once

#include <atomic>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "budget.h"
#include "log.h"
#include "metrics.h"
#include "mocapnet/thread_annotations.h"
#include "service.h"

namespace mocapnet::server {

class ZmqFront {
 public:
  static constexpr size_t kMaxQueuedRequests = 4096;  // beyond: refused with 503 at once
  // On Stop(): requests still arriving are refused until none came for
  // kStopQuietMs, for at most kStopDrainMs.
  static constexpr int kStopQuietMs = 50, kStopDrainMs = 1000;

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
    ByteBudget::Reservation reservation;  // payload's bytes
  };

  // Reply bytes handed to libzmq and not yet written out, per peer identity.
  class UnreadReplies {
   public:
    // At most `total` bytes for all peers, total / kUnreadZmqPeerShare for one.
    explicit UnreadReplies(size_t total) : max_total_(total), max_per_peer_(total / kUnreadZmqPeerShare) {}
    // Whether `peer` may get another reply now.
    bool Admits(const std::string& peer) const;
    // A message holding `reply` whose bytes count for `peer` until libzmq frees it.
    zmq::message_t Message(const std::string& peer, std::string reply);
    size_t total() const;

   private:
    struct Held {
      std::string peer, reply;
    };
    // libzmq's free callback (on one of its threads); `hint` is the ledger.
    static void Free(void* data, void* hint);
    const size_t max_total_, max_per_peer_;
    mutable Mutex mutex_;
    std::map<std::string, size_t> by_peer_ GUARDED_BY(mutex_);
    size_t total_ GUARDED_BY(mutex_) = 0;
    // The replies libzmq holds, by the address of their bytes. Free finds
    // them here under mutex_ rather than through a pointer libzmq carried:
    // libzmq's lock-free hand-over between threads is invisible to
    // ThreadSanitizer, this mutex is not.
    std::map<const void*, std::unique_ptr<Held>> held_ GUARDED_BY(mutex_);
  };

  void WorkerLoop(int index);
  // The first queued job whose peer may have another worker, or jobs_.end().
  std::deque<Job>::iterator NextJob() REQUIRES(mutex_);
  void Accept(std::vector<zmq::message_t> parts);
  void SendReply(std::vector<zmq::message_t>& envelope, const std::string& reply);
  // On stop: answers every request already received but not read yet with
  // 503 shutting_down, so no client waits for a reply that never comes.
  void RefuseWaiting();
  // Counts a request dropped because its peer does not read its replies.
  void CountUnread();

  Service* const service_;
  Metrics* const metrics_;
  Logger* const log_;
  UnreadReplies unread_;  // before context_: libzmq frees messages until the context ends
  zmq::context_t context_;
  zmq::socket_t front_, replies_;
  std::string endpoint_, replies_endpoint_;

  Mutex mutex_;
  CondVar work_ready_;
  std::deque<Job> jobs_ GUARDED_BY(mutex_);
  bool workers_stop_ GUARDED_BY(mutex_) = false;
  std::map<std::string, int> working_by_peer_ GUARDED_BY(mutex_);  // jobs being worked on, by peer identity
  int in_flight_ = 0;  // accepted, reply not sent yet (I/O thread only)
  std::atomic<bool> stopping_{false};
  std::vector<std::thread> workers_;
};

}  // namespace mocapnet::server
