// ByteBudget: a bound on the request bytes the server holds at once.
//
// Both fronts reserve a request's bytes before reading (HTTP: its body;
// ZeroMQ: a queued message) and release them when it has been answered, so
// the memory requests cost is bounded by the budget times the measured
// amplification (server/README.md, "Memory budget"), however many clients
// send at once. A request that does not fit waits a moment (HTTP) or is
// refused at once (ZeroMQ: its I/O thread never waits), then gets 503
// server_busy.
//
// Thread safety: every method may be called from any thread.
#pragma once

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <mutex>
#include <utility>

#include "mocapnet/server/server.h"

namespace mocapnet::server {

// A parsed request costs at most this many times its size in memory
// (ParseJson's estimate: the values and two copies of the largest array at
// each depth; Service::ParseRequest); a document of many tiny values that
// would take more is refused while it is read (413 body_too_large). A
// request of keypoints takes 2-4 times its size, one of zeros ("0,0,0") 8
// times.
inline constexpr size_t kJsonAmplification = 12;
// A request body or message held: the bytes read (HttpWire, libzmq), the
// library's or the queue's copy, and its parse.
inline constexpr size_t kRequestAmplification = 2 + kJsonAmplification;
// One frame of a session (SequenceMotion: its row, and for the offline filter
// the unfiltered estimate), with the vectors' spare capacity: an upper bound
// (3.9 KiB measured for 4 offline sessions of 1500 frames).
inline constexpr size_t kSessionFrameBytes = 4608;
// One frame of a reply while it is built and sent (a BVH's motion and text
// with the library's copy; over ZeroMQ the JSON around it): an upper bound.
inline constexpr size_t kReplyFrameBytes = 5120;
// The share of ServerOptions::max_unread_zmq_bytes (replies handed to libzmq
// that peers have not read yet, all peers) one peer may hold; ZmqFront drops
// a peer's requests beyond it.
inline constexpr size_t kUnreadZmqPeerShare = 8;

// The most memory the limits let the server use above its baseline (the
// models and idle threads), by term (server/README.md, "Memory budget").
struct MemoryBudget {
  size_t requests = 0;    // request bytes held at once x kRequestAmplification
  size_t replies = 0;     // every serving thread building the largest reply
  size_t sessions = 0;    // every session full
  size_t zmq_unread = 0;  // --max-unread-zmq-bytes
  size_t total() const { return requests + replies + sessions + zmq_unread; }
};

inline MemoryBudget MemoryBudgetFor(const ServerOptions& o) {
  MemoryBudget b;
  b.requests = std::max(o.max_request_bytes, o.max_body_bytes) * kRequestAmplification;
  const size_t largest_reply_frames = static_cast<size_t>(std::max(o.sessions.max_frames, o.max_frames_per_request));
  b.replies = static_cast<size_t>(o.http_threads + o.zmq_threads) * largest_reply_frames * kReplyFrameBytes;
  b.sessions = static_cast<size_t>(o.sessions.max_sessions) * static_cast<size_t>(o.sessions.max_frames) * kSessionFrameBytes;
  b.zmq_unread = o.zmq.empty() ? 0 : o.max_unread_zmq_bytes;
  return b;
}

class ByteBudget {
 public:
  explicit ByteBudget(size_t capacity) : capacity_(capacity) {}

  // Bytes held until it is destroyed or released; moves, never copies.
  class Reservation {
   public:
    Reservation() = default;
    Reservation(Reservation&& other) noexcept { *this = std::move(other); }
    Reservation& operator=(Reservation&& other) noexcept {
      Release();
      std::swap(budget_, other.budget_);
      std::swap(bytes_, other.bytes_);
      return *this;
    }
    ~Reservation() { Release(); }
    // Adds `bytes` to this reservation; false (nothing added) if the budget
    // cannot hold them.
    bool Grow(size_t bytes) { return Grow(bytes, std::chrono::milliseconds(0)); }
    // The same, waiting up to `wait` for other reservations to end.
    bool Grow(size_t bytes, std::chrono::milliseconds wait) {
      return budget_ && budget_->Take(bytes, wait) && (bytes_ += bytes, true);
    }
    void Release() {
      if (budget_) budget_->Give(bytes_);
      bytes_ = 0;
    }
    size_t bytes() const { return bytes_; }

   private:
    friend class ByteBudget;
    ByteBudget* budget_ = nullptr;
    size_t bytes_ = 0;
  };

  // An empty reservation that can grow within this budget.
  Reservation Open() {
    Reservation r;
    r.budget_ = this;
    return r;
  }

  size_t capacity() const { return capacity_; }
  size_t used() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return used_;
  }

 private:
  bool Take(size_t bytes, std::chrono::milliseconds wait) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!freed_.wait_for(lock, wait, [&] { return bytes <= capacity_ - used_; })) return false;
    used_ += bytes;
    return true;
  }
  void Give(size_t bytes) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      used_ -= bytes;
    }
    if (bytes > 0) freed_.notify_all();
  }

  const size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable freed_;
  size_t used_ = 0;
};

}  // namespace mocapnet::server
