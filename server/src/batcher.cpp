#include "batcher.h"

namespace mocapnet::server {

BatchingEstimator::BatchingEstimator(std::shared_ptr<const PoseModel> model, BatchingOptions options,
                                     std::function<void(int frames)> on_batch)
    : estimator_(std::move(model)), options_(options), on_batch_(std::move(on_batch)) {
  if (!options_.enabled) return;
  for (int i = 0; i < options_.workers; ++i) workers_.emplace_back([this] { WorkerLoop(); });
}

BatchingEstimator::~BatchingEstimator() {
  {
    MutexLock lock(&mutex_);
    stopping_ = true;
  }
  work_ready_.SignalAll();
  for (std::thread& t : workers_) t.join();
}

void BatchingEstimator::EstimateHere(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out,
                                     std::span<const int> classes) {
  std::unique_ptr<Estimator::Workspace> ws = TakeWorkspace();
  estimator_.Estimate(frames, out, ws.get(), classes);
  if (on_batch_) on_batch_(static_cast<int>(frames.size()));
  ReturnWorkspace(std::move(ws));
}

void BatchingEstimator::Enqueue(Request* request) {
  queue_.push_back(request);
  queued_frames_ += static_cast<int>(request->frames.size());
  // Under a hold, a worker may start only a full batch (the hold's end wakes them all).
  if (holds_ == 0 || queued_frames_ >= options_.max_batch_frames) work_ready_.Signal();
}

void BatchingEstimator::Estimate(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out,
                                 std::span<const int> classes) {
  if (frames.empty()) return;
  if (!options_.enabled) return EstimateHere(frames, out, classes);
  Request request{frames, out, classes, std::chrono::steady_clock::now(), {}};
  MutexLock lock(&mutex_);
  Enqueue(&request);
  while (!request.done) work_done_.Wait(&mutex_);
}

void BatchingEstimator::Submit(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out,
                               std::span<const int> classes, std::function<void()> done) {
  if (frames.empty() || !options_.enabled) {
    if (!frames.empty()) EstimateHere(frames, out, classes);
    done();
    return;
  }
  auto* request = new Request{frames, out, classes, std::chrono::steady_clock::now(), std::move(done)};
  MutexLock lock(&mutex_);
  Enqueue(request);
}

BatchingEstimator::Hold::Hold(BatchingEstimator* batcher) : batcher_(batcher) {
  MutexLock lock(&batcher_->mutex_);
  ++batcher_->holds_;
}

BatchingEstimator::Hold::~Hold() {
  if (!batcher_) return;
  {
    MutexLock lock(&batcher_->mutex_);
    --batcher_->holds_;
  }
  batcher_->work_ready_.SignalAll();
}

void BatchingEstimator::EstimateHeadings(std::span<const Keypoints2D> frames, std::span<Estimator::Heading> out) {
  std::unique_ptr<Estimator::Workspace> ws = TakeWorkspace();
  estimator_.EstimateHeadings(frames, out, ws.get());
  ReturnWorkspace(std::move(ws));
}

std::unique_ptr<Estimator::Workspace> BatchingEstimator::TakeWorkspace() {
  MutexLock lock(&pool_mutex_);
  if (pool_.empty()) return std::make_unique<Estimator::Workspace>();
  std::unique_ptr<Estimator::Workspace> ws = std::move(pool_.back());
  pool_.pop_back();
  return ws;
}

void BatchingEstimator::ReturnWorkspace(std::unique_ptr<Estimator::Workspace> ws) {
  MutexLock lock(&pool_mutex_);
  pool_.push_back(std::move(ws));
}

std::vector<BatchingEstimator::Request*> BatchingEstimator::TakeBatch() {
  // Wait for more frames while the batch is not full and a caller holds the
  // batches, or the oldest request has waited less than max_wait_us.
  const auto deadline = queue_.front()->arrived + std::chrono::microseconds(options_.max_wait_us);
  while (!stopping_ && !queue_.empty() && queued_frames_ < options_.max_batch_frames) {
    if (std::chrono::steady_clock::now() < deadline) {
      work_ready_.WaitUntil(&mutex_, deadline);
    } else if (holds_ > 0) {
      work_ready_.Wait(&mutex_);
    } else {
      break;
    }
  }
  std::vector<Request*> batch;
  int frames = 0;
  while (!queue_.empty()) {
    const int n = static_cast<int>(queue_.front()->frames.size());
    if (!batch.empty() && frames + n > options_.max_batch_frames) break;
    batch.push_back(queue_.front());
    queue_.pop_front();
    frames += n;
    queued_frames_ -= n;
  }
  return batch;
}

void BatchingEstimator::RunBatch(const std::vector<Request*>& batch, BatchBuffers* b) {
  if (batch.size() == 1) {
    estimator_.Estimate(batch[0]->frames, batch[0]->out, &b->ws, batch[0]->classes);
    if (on_batch_) on_batch_(static_cast<int>(batch[0]->frames.size()));
    return;
  }
  b->frames.clear();
  b->classes.clear();
  for (const Request* r : batch) {
    b->frames.insert(b->frames.end(), r->frames.begin(), r->frames.end());
    if (r->classes.empty()) b->classes.insert(b->classes.end(), r->frames.size(), -1);
    else b->classes.insert(b->classes.end(), r->classes.begin(), r->classes.end());
  }
  b->out.resize(b->frames.size());
  estimator_.Estimate(b->frames, b->out, &b->ws, b->classes);
  size_t next = 0;
  for (Request* r : batch) {
    std::copy(b->out.begin() + next, b->out.begin() + next + r->out.size(), r->out.begin());
    next += r->out.size();
  }
  if (on_batch_) on_batch_(static_cast<int>(b->frames.size()));
}

void BatchingEstimator::WorkerLoop() {
  BatchBuffers buffers;
  MutexLock lock(&mutex_);
  while (true) {
    while (!stopping_ && queue_.empty()) work_ready_.Wait(&mutex_);
    if (queue_.empty()) return;  // stopping, and nothing left to do
    std::vector<Request*> batch = TakeBatch();
    if (batch.empty()) continue;  // another worker took them while this one waited
    lock.Unlock();
    RunBatch(batch, &buffers);
    lock.Lock();
    size_t submitted = 0;
    for (Request* r : batch) {
      if (r->on_done) batch[submitted++] = r;
      else r->done = true;  // Estimate's callers return (their requests are on their stacks)
    }
    batch.resize(submitted);
    work_done_.SignalAll();
    lock.Unlock();
    for (Request* r : batch) {  // Submit's: called back, then gone
      r->on_done();
      delete r;
    }
    lock.Lock();
  }
}

}  // namespace mocapnet::server
