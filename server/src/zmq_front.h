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
// thread-safe). It reads every message up to kReadOnIoThreadBytes itself:
// refusals and the probes (health, ready) are answered at once, estimates go
// to the batcher (Service::StartEstimate) with a completion that builds the
// reply on the compute worker and queues it back to the I/O thread (an
// eventfd wakes its poll), which sends it. So no thread waits per estimate in
// flight, and a batch takes every estimate read in one wake-up (the I/O
// thread holds the batches while it submits them: BatchingEstimator::Hold);
// a lone small estimate while the batcher is idle runs on the I/O thread
// itself (BatchingEstimator::kMaxFramesRunHere frames at most). At most
// kEstimateWindowBatches batches of frames per compute worker are in the
// batcher at once; the rest wait in the front's queue (so that Stop() can
// refuse them). Everything else (sessions, convert, metrics, models,
// skeleton, larger messages, and estimates with batching off) goes to a pool
// of --zmq-threads workers, which queue their replies back the same way.
//
// Bounds: a queued request's bytes are reserved in the Service's ByteBudget
// (503 server_busy when spent, as at kMaxQueuedRequests). Replies a peer has
// not read yet are counted per peer until libzmq has written them (the
// message's free callback): while a peer has an eighth of
// --max-unread-zmq-bytes or more waiting (kUnreadZmqPeerShare), or all peers
// together --max-unread-zmq-bytes, its requests are
// dropped unanswered (metric route "unread", error "reply_backlog"), so a
// peer that does not read costs the server a bounded amount, not its memory.
// One peer's requests occupy at most all workers but one at a time, and its
// estimates at most the estimate window less one batch (the rest wait their
// turn in the queue), so other peers are still served.
//
// Thread safety: Bind(), then Run() on one thread; Stop() from any thread
// makes Run() stop reading requests, answer those queued but not started
// (and those still arriving, see kStopQuietMs) with 503 shutting_down, wait
// for the ones in flight (workers and batcher), send their replies and return.
#pragma once

#include <atomic>
#include <chrono>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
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
  // Messages up to this size (about 25 frames) are read on the I/O thread;
  // larger ones by a worker, so that one cannot hold the socket for long.
  static constexpr size_t kReadOnIoThreadBytes = 64 << 10;
  // The I/O thread's longest sleep in poll (it checks for a stop at least this often).
  static constexpr int kPollMs = 50;
  // Messages read per wake-up before the I/O thread submits them and sends replies.
  static constexpr int kMaxReadsPerWake = 256;
  // Frames of estimates in the batcher at once: this many full batches per compute worker.
  static constexpr int kEstimateWindowBatches = 2;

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
  using Clock = std::chrono::steady_clock;

  // A request message read: its id, route (a metric label), op, body and
  // client (Service::Admit); or the refusal.
  struct Read {
    json id;
    std::string route = "invalid";
    std::string op;
    json body;
    std::string client;
    std::optional<Reply> refused;
  };

  struct Job {
    std::vector<zmq::message_t> envelope;
    std::string payload;  // the message, when not read yet (`read` empty)
    std::string address;
    ByteBudget::Reservation reservation;  // payload's bytes
    std::optional<Read> read;             // read on the I/O thread
    Clock::time_point start;              // when it was received
  };

  // A reply for the I/O thread to send: the envelope and the reply; no parts
  // for a request dropped because its peer does not read.
  struct Outgoing {
    std::vector<zmq::message_t> parts;
    std::string peer;         // of an estimate submitted by the I/O thread:
    int estimate_frames = 0;  // its frames, out of the window again
  };

  // Replies handed to the I/O thread from any thread; `fd()` (an eventfd)
  // is readable once woken (at most once between two Takes). As the
  // batcher's CompletionSink, a batch's replies are queued and the I/O
  // thread woken once after the last (Flush): woken per reply, on one core
  // it took the core from the compute worker after every reply.
  class Outbox final : public CompletionSink {
   public:
    Outbox();
    ~Outbox();
    // Queues a reply and wakes the I/O thread.
    void Put(Outgoing reply);
    // Queues a reply without waking the I/O thread: Flush() does.
    void Queue(Outgoing reply);
    void Flush() override;
    // The I/O thread's replies are not woken for: it takes them (SendReplies)
    // before it polls again, and the eventfd's write and read would be two
    // system calls per request at concurrency 1.
    void RunBy(std::thread::id io_thread);
    std::vector<Outgoing> Take();
    int fd() const { return fd_; }

   private:
    void Wake() REQUIRES(mutex_);
    const int fd_;
    Mutex mutex_;
    std::vector<Outgoing> replies_ GUARDED_BY(mutex_);
    bool woken_ GUARDED_BY(mutex_) = false;  // the eventfd written since the last Take
    std::thread::id io_thread_ GUARDED_BY(mutex_);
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

  Read ReadRequest(std::string_view payload, const std::string& address);
  // The Service's reply to a read request (its refusal, or the op's).
  Reply Answer(const Read& r);
  // The reply message to `reply`, counted in the metrics (from `start`).
  std::string Finish(const json& id, const std::string& route, Reply reply, Clock::time_point start);
  void WorkerLoop();
  // The first queued job whose peer may have another worker, or jobs_.end().
  std::deque<Job>::iterator NextJob() REQUIRES(mutex_);
  // I/O thread: reads the messages waiting (at most kMaxReadsPerWake).
  void ReadMessages();
  void Accept(std::vector<zmq::message_t> parts);
  // I/O thread: hands queued estimates to the batcher while the window has room.
  void StartEstimates();
  void StartEstimate(Job job, int frames);
  // I/O thread: sends the replies in the outbox.
  void SendReplies();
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
  Outbox outbox_;
  zmq::context_t context_;
  zmq::socket_t front_;
  std::string endpoint_;

  Mutex mutex_;
  CondVar work_ready_;
  std::deque<Job> jobs_ GUARDED_BY(mutex_);  // for the workers
  bool workers_stop_ GUARDED_BY(mutex_) = false;
  std::map<std::string, int> working_by_peer_ GUARDED_BY(mutex_);  // jobs being worked on, by peer identity
  // I/O thread only:
  std::deque<Job> estimates_;  // read, not in the batcher yet
  int estimate_frames_ = 0;    // in the batcher
  std::map<std::string, int> estimate_frames_by_peer_;
  int in_flight_ = 0;  // accepted, reply not sent yet
  std::atomic<bool> stopping_{false};
  std::vector<std::thread> workers_;
};

}  // namespace mocapnet::server
