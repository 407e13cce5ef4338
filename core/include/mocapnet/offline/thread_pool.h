// ThreadPool: a fixed team of threads that runs one function on all of them
// at once, for the trainer's per-encoder work (mlp_trainer.h).
//
// Run(fn) calls fn(0) on the calling thread and fn(1) .. fn(size-1) on the
// pool's workers, and returns when all of them have returned: a fork-join,
// not a task queue (the callers split their work themselves, e.g. through
// an atomic counter). A pool of size 1 has no worker and calls fn(0) inline.
// fn must not throw (a worker has nobody to hand an exception to).
//
// Thread safety: Run is called from one thread at a time (the owner); the
// destructor stops and joins the workers.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace mocapnet::offline {

class ThreadPool {
 public:
  // size >= 1 threads, the caller counted.
  explicit ThreadPool(int size);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return size_; }
  void Run(const std::function<void(int)>& fn);

 private:
  void Loop(int index);

  const int size_;
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable start_cv_, done_cv_;
  std::uint64_t generation_ = 0;  // bumped per Run (and at stop): wakes the workers
  int pending_ = 0;               // workers still running the current job
  bool stop_ = false;
  const std::function<void(int)>* job_ = nullptr;
};

}  // namespace mocapnet::offline
