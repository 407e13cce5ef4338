#include "batcher.h"

#include <algorithm>

#include "thread_name.h"

namespace mocapnet::server {

BatchingEstimator::BatchingEstimator(std::shared_ptr<const PoseModel> model, BatchingOptions options,
                                     std::function<void(int frames)> on_batch)
    : estimator_(std::move(model)), options_(options), on_batch_(std::move(on_batch)) {
  if (!options_.enabled) return;
  for (int i = 0; i < options_.workers; ++i) {
    workers_.emplace_back([this] {
      NameThisThread("mn-estimate");
      WorkerLoop();
    });
  }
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

bool BatchingEstimator::StartHere(size_t frames) {
  // Only while the load is one request at a time: under a steady load the
  // first caller after a batch would otherwise run alone and split the batch.
  if (!queue_.empty() || running_ > 0 || holds_ > 0 || last_batch_frames_ > 1 ||
      frames > static_cast<size_t>(kMaxFramesRunHere)) {
    return false;
  }
  ++running_;
  return true;
}

void BatchingEstimator::Finished(int frames, Clock::duration took) {
  --running_;
  const bool counts = frames <= options_.max_batch_frames;  // a request running alone says nothing of the load
  last_batch_frames_ = counts ? frames : 0;
  last_batch_time_ = counts ? took : Clock::duration{};
}

bool BatchingEstimator::RunHereIfAlone(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out,
                                       std::span<const int> classes) {
  {
    MutexLock lock(&mutex_);
    if (!StartHere(frames.size())) return false;
  }
  const Clock::time_point started = Clock::now();
  EstimateHere(frames, out, classes);
  const Clock::duration took = Clock::now() - started;
  MutexLock lock(&mutex_);
  Finished(static_cast<int>(frames.size()), took);
  return true;
}

void BatchingEstimator::Estimate(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out,
                                 std::span<const int> classes) {
  if (frames.empty()) return;
  if (!options_.enabled) return EstimateHere(frames, out, classes);
  if (RunHereIfAlone(frames, out, classes)) return;
  Request request{frames, out, classes, Clock::now(), {}};
  MutexLock lock(&mutex_);
  Enqueue(&request);
  while (!request.done) work_done_.Wait(&mutex_);
}

void BatchingEstimator::Submit(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out,
                               std::span<const int> classes, std::function<void()> done, CompletionSink* sink) {
  const bool here = frames.empty() || !options_.enabled || RunHereIfAlone(frames, out, classes);
  if (here) {
    if (!frames.empty() && !options_.enabled) EstimateHere(frames, out, classes);
    done();
    if (sink) sink->Flush();
    return;
  }
  auto* request = new Request{frames, out, classes, Clock::now(), std::move(done), sink};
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
  // batches, or the oldest request has waited less than max_wait_us, or
  // (pacing) fewer than half of the last load are waiting and the oldest has
  // waited less than the last batch's compute time.
  const Clock::time_point oldest = queue_.front()->arrived;
  const auto deadline = oldest + std::chrono::microseconds(options_.max_wait_us);
  const int paced_frames =
      options_.pacing ? std::min(options_.max_batch_frames, (last_batch_frames_ + queued_frames_ + 1) / 2) : 0;
  const auto paced_deadline = oldest + last_batch_time_;
  while (!stopping_ && !queue_.empty() && queued_frames_ < options_.max_batch_frames) {
    const Clock::time_point now = Clock::now();
    if (now < deadline) {
      work_ready_.WaitUntil(&mutex_, deadline);
    } else if (holds_ > 0) {
      work_ready_.Wait(&mutex_);
    } else if (queued_frames_ < paced_frames && now < paced_deadline) {
      work_ready_.WaitUntil(&mutex_, paced_deadline);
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

int BatchingEstimator::RunBatch(const std::vector<Request*>& batch, BatchBuffers* b) {
  if (batch.size() == 1) {
    const int frames = static_cast<int>(batch[0]->frames.size());
    estimator_.Estimate(batch[0]->frames, batch[0]->out, &b->ws, batch[0]->classes);
    if (on_batch_) on_batch_(frames);
    return frames;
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
  return static_cast<int>(b->frames.size());
}

void BatchingEstimator::WorkerLoop() {
  BatchBuffers buffers;
  MutexLock lock(&mutex_);
  while (true) {
    while (!stopping_ && queue_.empty()) work_ready_.Wait(&mutex_);
    if (queue_.empty()) return;  // stopping, and nothing left to do
    std::vector<Request*> batch = TakeBatch();
    if (batch.empty()) continue;  // another worker took them while this one waited
    ++running_;
    lock.Unlock();
    const Clock::time_point started = Clock::now();
    const int frames = RunBatch(batch, &buffers);
    const Clock::duration took = Clock::now() - started;
    lock.Lock();
    Finished(frames, took);
    size_t submitted = 0;
    for (Request* r : batch) {
      if (r->on_done) batch[submitted++] = r;
      else r->done = true;  // Estimate's callers return (their requests are on their stacks)
    }
    batch.resize(submitted);
    work_done_.SignalAll();
    lock.Unlock();
    std::vector<CompletionSink*> sinks;  // each once, after every callback of the batch
    for (Request* r : batch) {  // Submit's: called back, then gone
      r->on_done();
      if (r->sink && std::find(sinks.begin(), sinks.end(), r->sink) == sinks.end()) sinks.push_back(r->sink);
      delete r;
    }
    for (CompletionSink* sink : sinks) sink->Flush();
    lock.Lock();
  }
}

}  // namespace mocapnet::server
