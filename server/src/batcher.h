// BatchingEstimator: dynamic batching of concurrent requests for one model.
//
// Callers on many threads hand in their frames and block until they are
// estimated. Worker threads take the waiting requests together, up to
// max_batch_frames frames, and run them as one forward pass: a batch costs
// far less per frame than single frames (mocapnet bench). A worker that finds
// fewer frames than the maximum waits at most max_wait_us after the oldest
// request arrived for more to come; while workers are busy, requests pile up
// and batch without any wait. A request larger than the maximum runs alone.
// Results are exactly those of Estimator::Estimate on each request alone
// (the estimator's batch and single-frame paths agree bitwise).
//
// With batching disabled, each caller runs its own frames on its own thread
// (a workspace from a pool), which is the baseline the batching is measured
// against.
//
// Thread safety: Estimate() may be called from any number of threads. The
// destructor finishes every queued request, then joins the workers.
#pragma once

#include <chrono>
#include <deque>
#include <functional>
#include <memory>
#include <span>
#include <thread>
#include <vector>

#include "mocapnet/estimator.h"
#include "mocapnet/server/server.h"
#include "mocapnet/thread_annotations.h"

namespace mocapnet::server {


class BatchingEstimator {
 public:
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
  // The orientation encoder alone (cheap: one network), on the caller's thread.
  void EstimateHeadings(std::span<const Keypoints2D> frames, std::span<Estimator::Heading> out);

  const Estimator& estimator() const { return estimator_; }

 private:
  struct Request {
    std::span<const Keypoints2D> frames;
    std::span<PoseEstimate> out;
    std::span<const int> classes;
    std::chrono::steady_clock::time_point arrived;
    bool done = false;  // guarded by mutex_
  };

  void WorkerLoop();
  // Takes the requests of the next batch off the queue.
  std::vector<Request*> TakeBatch() REQUIRES(mutex_);
  // Buffers a worker reuses from batch to batch.
  struct BatchBuffers {
    Estimator::Workspace ws;
    std::vector<Keypoints2D> frames;
    std::vector<PoseEstimate> out;
    std::vector<int> classes;
  };
  void RunBatch(const std::vector<Request*>& batch, BatchBuffers* buffers);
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
  std::vector<std::thread> workers_;

  Mutex pool_mutex_;  // workspaces of the unbatched path
  std::vector<std::unique_ptr<Estimator::Workspace>> pool_ GUARDED_BY(pool_mutex_);
};

}  // namespace mocapnet::server
