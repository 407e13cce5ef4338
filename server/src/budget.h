// ByteBudget: a bound on the request bytes the server holds at once.
//
// Both fronts reserve a request's bytes before reading (HTTP: its body;
// ZeroMQ: a queued message) and release them when it has been answered, so
// the memory requests cost is bounded by the budget times the measured
// amplification (server/README.md, "Memory budget"), however many clients
// send at once. A request that does not fit is refused with 503
// server_busy instead of waiting.
//
// Thread safety: every method may be called from any thread.
#pragma once

#include <cstddef>
#include <mutex>
#include <utility>

namespace mocapnet::server {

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
    bool Grow(size_t bytes) { return budget_ && budget_->Take(bytes) && (bytes_ += bytes, true); }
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
  bool Take(size_t bytes) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (bytes > capacity_ - used_) return false;
    used_ += bytes;
    return true;
  }
  void Give(size_t bytes) {
    std::lock_guard<std::mutex> lock(mutex_);
    used_ -= bytes;
  }

  const size_t capacity_;
  mutable std::mutex mutex_;
  size_t used_ = 0;
};

}  // namespace mocapnet::server
