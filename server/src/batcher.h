// BatchingEstimator: dynamic batching of concurrent requests for one model.
//
// Callers hand in their frames and either block until they are estimated
// (Estimate) or return at once and are called back (Submit). Worker threads
// take the waiting requests together, up to max_batch_frames frames, and run
// them as one forward pass: a batch costs far less per frame than single
// frames (mocapnet bench). The batch follows the queue: a worker takes
// whatever is waiting, so while workers are busy requests pile up and batch,
// and a lone request runs at once. A worker that finds fewer frames than the
// maximum waits for more only while a caller holds the batches (Hold: it is
// about to submit more) or, if max_wait_us > 0, until max_wait_us after the
// oldest request arrived. A request larger than the maximum runs alone.
//
// Pacing (BatchingOptions::pacing): a worker that runs every batch as soon
// as it finds one splits a steady load into many small batches (on one core,
// each batch's replies bring their callers back while the next batch runs,
// a few at a time). So a worker that finds fewer frames waiting than half of
// the load it last saw (the frames of the batch just finished, whose callers
// are likely to come back, plus those waiting) waits for them, for at most
// the last batch's compute time after the oldest waiting request arrived.
// The load then settles into two alternating batches of about half each,
// and the worker stays busy; a lone caller finds its request half of the
// load and runs at once.
//
// A lone request runs on the caller's thread: when no forward pass is
// running, nothing waits, no caller holds the batches and the last forward
// pass was a lone request too (the load is one request at a time), Estimate and
// Submit run a request of at most kMaxFramesRunHere frames themselves (with
// a workspace from a pool), which saves two thread hand-offs (to a worker
// and back) that at concurrency 1 are most of what the batcher adds to a
// round trip. Submit then calls `done` before returning.
// Results are exactly those of Estimator::Estimate on each request alone
// (the estimator's batch and single-frame paths agree bitwise).
//
// With batching disabled, each caller runs its own frames on its own thread
// (a workspace from a pool), which is the baseline the batching is measured
// against.
//
// A submitted request may name a CompletionSink: once a worker has called
// back every request of a batch, it flushes each sink those requests named,
// once (a front that queues its replies for an I/O thread wakes that thread
// once per batch, not once per reply; woken per reply, it took the core from
// the worker after each callback on a single-core server).
//
// Thread safety: Estimate(), Submit() and Holds may be used from any number
// of threads. The destructor finishes every queued request (calling its
// `done`), then joins the workers.
#pragma once

#include <chrono>
#include <deque>
#include <functional>
#include <memory>
#include <span>
#include <thread>
#include <utility>
#include <vector>

#include "mocapnet/estimator.h"
#include "mocapnet/server/server.h"
#include "mocapnet/thread_annotations.h"

namespace mocapnet::server {

// Where the callbacks of submitted requests go (BatchingEstimator::Submit):
// Flush() is called after the `done` of the last request of a batch that
// named it, on the same thread (so after every `done` it has had so far).
class CompletionSink {
 public:
  virtual void Flush() = 0;

 protected:
  ~CompletionSink() = default;
};

class BatchingEstimator {
 public:
  // The most frames a caller's thread runs itself (about 3 ms at lambda 1.0
  // on one core of the 2-core development machine: an I/O thread that
  // submits is not held longer).
  static constexpr int kMaxFramesRunHere = 8;

  // on_batch(frames) is called after every forward pass (for metrics).
  BatchingEstimator(std::shared_ptr<const PoseModel> model, BatchingOptions options,
                    std::function<void(int frames)> on_batch);
  ~BatchingEstimator();
  BatchingEstimator(const BatchingEstimator&) = delete;
  BatchingEstimator& operator=(const BatchingEstimator&) = delete;

  // Estimates frames.size() frames into out (same size); blocks until done.
  // `classes` is empty or forces each frame's class (Estimator::Estimate).
  void Estimate(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out,
                std::span<const int> classes = {});
  // The same without blocking: queues the frames and returns; `done` runs on
  // a compute worker once `out` is filled (frames, out and classes must stay
  // valid until then; `done` should be short: the next batch waits for it).
  // With batching disabled, no frames, or a lone request (above), runs on
  // the caller's thread and calls `done` before returning. A `sink` (not
  // null) is flushed after `done`: at once on the caller's thread, or after
  // the last callback of the batch on the worker's.
  void Submit(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out, std::span<const int> classes,
              std::function<void()> done, CompletionSink* sink = nullptr);

  // While a Hold lives, workers start no batch of fewer than max_batch_frames
  // frames: a caller about to submit several requests (a front reading every
  // message waiting on its socket) holds the batches so that its requests go
  // out together, without a fixed wait. Moves, never copies.
  class Hold {
   public:
    explicit Hold(BatchingEstimator* batcher);
    Hold(Hold&& other) noexcept : batcher_(std::exchange(other.batcher_, nullptr)) {}
    Hold& operator=(Hold&&) = delete;
    ~Hold();

   private:
    BatchingEstimator* batcher_;
  };
  // The orientation encoder alone (cheap: one network), on the caller's thread.
  void EstimateHeadings(std::span<const Keypoints2D> frames, std::span<Estimator::Heading> out);

  const Estimator& estimator() const { return estimator_; }

 private:
  using Clock = std::chrono::steady_clock;
  struct Request {
    std::span<const Keypoints2D> frames;
    std::span<PoseEstimate> out;
    std::span<const int> classes;
    Clock::time_point arrived;
    std::function<void()> on_done;  // Submit's (the request is then owned by the queue); Estimate's: empty
    CompletionSink* sink = nullptr;  // Submit's, flushed after the batch's callbacks
    bool done = false;  // guarded by mutex_
  };

  void WorkerLoop();
  // Runs frames on the caller's thread (batching disabled).
  void EstimateHere(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out, std::span<const int> classes);
  void Enqueue(Request* request) REQUIRES(mutex_);
  // Whether a request of `frames` frames may run on its caller's thread now
  // (a lone request); if so, counts it as running.
  bool StartHere(size_t frames) REQUIRES(mutex_);
  // The end of a forward pass of `frames` frames that took `took` (pacing).
  void Finished(int frames, Clock::duration took) REQUIRES(mutex_);
  // Runs a lone request on the caller's thread (StartHere) and returns true,
  // or returns false at once: the request is to be queued.
  bool RunHereIfAlone(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out, std::span<const int> classes)
      EXCLUDES(mutex_);
  // Takes the requests of the next batch off the queue.
  std::vector<Request*> TakeBatch() REQUIRES(mutex_);
  // Buffers a worker reuses from batch to batch.
  struct BatchBuffers {
    Estimator::Workspace ws;
    std::vector<Keypoints2D> frames;
    std::vector<PoseEstimate> out;
    std::vector<int> classes;
  };
  // Returns the batch's frames.
  int RunBatch(const std::vector<Request*>& batch, BatchBuffers* buffers);
  std::unique_ptr<Estimator::Workspace> TakeWorkspace();
  void ReturnWorkspace(std::unique_ptr<Estimator::Workspace> ws);

  const Estimator estimator_;
  const BatchingOptions options_;
  const std::function<void(int)> on_batch_;

  Mutex mutex_;
  CondVar work_ready_, work_done_;
  std::deque<Request*> queue_ GUARDED_BY(mutex_);
  int queued_frames_ GUARDED_BY(mutex_) = 0;
  bool stopping_ GUARDED_BY(mutex_) = false;
  int holds_ GUARDED_BY(mutex_) = 0;  // Holds alive
  int running_ GUARDED_BY(mutex_) = 0;  // forward passes running (workers' and callers')
  // The last batch run (pacing): its frames (0 when it was larger than
  // max_batch_frames: a request running alone says nothing of the load) and
  // how long its forward pass took.
  int last_batch_frames_ GUARDED_BY(mutex_) = 0;
  Clock::duration last_batch_time_ GUARDED_BY(mutex_){};
  std::vector<std::thread> workers_;

  Mutex pool_mutex_;  // workspaces of the unbatched path
  std::vector<std::unique_ptr<Estimator::Workspace>> pool_ GUARDED_BY(pool_mutex_);
};

}  // namespace mocapnet::server
