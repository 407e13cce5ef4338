#include "batcher.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <future>
#include <mutex>
#include <thread>

#include "testing.h"

namespace mocapnet::server {
namespace {

std::shared_ptr<const PoseModel> LoadModel() {
  static std::shared_ptr<const PoseModel> model = *PoseModel::Load(MOCAPNET_SOURCE_DIR "/models/lambda-2.0");
  return model;
}

std::vector<Keypoints2D> Points(int n) {
  const testing::WalkFrames walk = testing::MakeWalkFrames(n);
  std::vector<Keypoints2D> points;
  for (const DetectedPerson& p : walk.people) points.push_back(*ToInternal(p, walk.camera));
  return points;
}

// What the estimator alone gives for `points`.
std::vector<PoseEstimate> EstimatedAlone(const std::vector<Keypoints2D>& points) {
  const Estimator reference(LoadModel());
  Estimator::Workspace ws;
  std::vector<PoseEstimate> expected(points.size());
  reference.Estimate(points, expected, &ws);
  return expected;
}

// Many threads asking at once get exactly what the estimator alone gives,
// and with batching on, some of their requests share a forward pass.
void ExpectSameAsEstimatorUnderConcurrency(bool batching) {
  const std::vector<Keypoints2D> points = Points(48);
  const std::vector<PoseEstimate> expected = EstimatedAlone(points);

  std::atomic<int> largest_batch{0}, passes{0};
  BatchingOptions options;
  options.enabled = batching;
  options.max_batch_frames = 32;
  options.max_wait_us = 20000;  // generous, so that concurrent callers surely meet
  options.workers = 2;
  BatchingEstimator batcher(LoadModel(), options, [&](int frames) {
    ++passes;
    int seen = largest_batch.load();
    while (frames > seen && !largest_batch.compare_exchange_weak(seen, frames)) {
    }
  });
  constexpr int kThreads = 8;
  std::vector<std::vector<PoseEstimate>> got(kThreads, std::vector<PoseEstimate>(points.size() / kThreads));
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      const size_t per = points.size() / kThreads;
      for (size_t i = 0; i < per; ++i) {  // one frame per call, as single-frame clients do
        batcher.Estimate({&points[t * per + i], 1}, {&got[t][i], 1});
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (int t = 0; t < kThreads; ++t) {
    for (size_t i = 0; i < got[t].size(); ++i) {
      const PoseEstimate& e = expected[t * got[t].size() + i];
      EXPECT_EQ(got[t][i].class_index, e.class_index);
      EXPECT_EQ(got[t][i].channels, e.channels) << "thread " << t << " frame " << i;
    }
  }
  if (batching) {
    EXPECT_GT(largest_batch.load(), 1);
    EXPECT_LT(passes.load(), static_cast<int>(points.size()));
  } else {
    EXPECT_EQ(largest_batch.load(), 1);
  }
}

TEST(BatchingEstimator, BatchedResultsEqualTheEstimatorAlone) { ExpectSameAsEstimatorUnderConcurrency(true); }

TEST(BatchingEstimator, UnbatchedResultsEqualTheEstimatorAlone) { ExpectSameAsEstimatorUnderConcurrency(false); }

TEST(BatchingEstimator, RequestsLargerThanTheMaximumRunWhole) {
  const std::vector<Keypoints2D> points = Points(40);
  BatchingOptions options;
  options.max_batch_frames = 8;
  std::vector<int> batches;
  std::mutex m;
  BatchingEstimator batcher(LoadModel(), options, [&](int frames) {
    std::lock_guard<std::mutex> lock(m);
    batches.push_back(frames);
  });
  std::vector<PoseEstimate> out(points.size());
  batcher.Estimate(points, out);
  EXPECT_EQ(batches, std::vector<int>{40});
  for (const PoseEstimate& e : out) EXPECT_EQ(e.result, FrameResult::kOk);
}

// Requests submitted while the batches are held go out as one forward pass
// when the hold ends, each called back with what the estimator alone gives.
TEST(BatchingEstimator, RequestsSubmittedUnderAHoldShareOneForwardPass) {
  const std::vector<Keypoints2D> points = Points(10);
  const std::vector<PoseEstimate> expected = EstimatedAlone(points);

  BatchingOptions options;
  options.max_wait_us = 0;
  options.workers = 2;
  std::vector<int> batches;
  std::mutex m;
  std::atomic<int> called_back{0};
  std::vector<PoseEstimate> out(points.size());
  {
    BatchingEstimator batcher(LoadModel(), options, [&](int frames) {
      std::lock_guard<std::mutex> lock(m);
      batches.push_back(frames);
    });
    BatchingEstimator::Hold hold(&batcher);
    for (size_t i = 0; i < points.size(); ++i) batcher.Submit({&points[i], 1}, {&out[i], 1}, {}, [&] { ++called_back; });
  }  // the hold ends, then the batcher finishes what is queued
  EXPECT_EQ(called_back.load(), static_cast<int>(points.size()));
  EXPECT_EQ(batches, std::vector<int>{10});
  for (size_t i = 0; i < points.size(); ++i) EXPECT_EQ(out[i].channels, expected[i].channels) << "frame " << i;
}

// One request at a time (nothing running, waiting or held) skips the hand-off
// to a worker: it runs on its caller's thread, as the estimator alone would.
TEST(BatchingEstimator, ALoneRequestRunsOnItsCallersThread) {
  const std::vector<Keypoints2D> points = Points(2);
  const std::vector<PoseEstimate> expected = EstimatedAlone(points);
  BatchingEstimator batcher(LoadModel(), BatchingOptions{}, nullptr);
  std::vector<PoseEstimate> out(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    std::thread::id ran_on;
    batcher.Submit({&points[i], 1}, {&out[i], 1}, {}, [&] { ran_on = std::this_thread::get_id(); });
    EXPECT_EQ(ran_on, std::this_thread::get_id()) << "request " << i << " was called back before Submit returned";
    EXPECT_EQ(out[i].channels, expected[i].channels) << "frame " << i;
  }
}

// Once a forward pass has batched several requests, the load is more than
// one at a time: the next request goes to a worker, so that the first caller
// after a batch does not run alone and split the next one.
TEST(BatchingEstimator, AfterABatchOfSeveralTheNextRequestGoesToAWorker) {
  const std::vector<Keypoints2D> points = Points(11);
  std::vector<PoseEstimate> out(points.size());
  std::vector<int> batches;
  std::mutex m;
  std::promise<void> first_batch;
  BatchingEstimator batcher(LoadModel(), BatchingOptions{}, [&](int frames) {
    std::lock_guard<std::mutex> lock(m);
    batches.push_back(frames);
    if (batches.size() == 1) first_batch.set_value();
  });
  {
    BatchingEstimator::Hold hold(&batcher);
    for (size_t i = 0; i < 10; ++i) batcher.Submit({&points[i], 1}, {&out[i], 1}, {}, [] {});
  }
  first_batch.get_future().wait();
  std::promise<std::thread::id> ran_on;
  batcher.Submit({&points[10], 1}, {&out[10], 1}, {}, [&] { ran_on.set_value(std::this_thread::get_id()); });
  EXPECT_NE(ran_on.get_future().get(), std::this_thread::get_id());
  std::lock_guard<std::mutex> lock(m);
  EXPECT_EQ(batches, (std::vector<int>{10, 1}));
}

// Records the callbacks a sink saw before each of its flushes.
class CountingSink : public CompletionSink {
 public:
  void Flush() override {
    std::lock_guard<std::mutex> lock(mutex);
    flushes.push_back(called_back);
  }
  std::mutex mutex;
  int called_back = 0;         // guarded by mutex
  std::vector<int> flushes;    // callbacks seen at each flush; guarded by mutex
};

// A batch's requests that name a sink flush it once, after the last of their
// callbacks; a lone request on its caller's thread flushes it before Submit returns.
TEST(BatchingEstimator, ABatchFlushesItsRequestsSinkOnceAfterTheirCallbacks) {
  const std::vector<Keypoints2D> points = Points(7);
  std::vector<PoseEstimate> out(points.size());
  CountingSink sink, other;
  {
    BatchingEstimator batcher(LoadModel(), BatchingOptions{}, nullptr);
    BatchingEstimator::Hold hold(&batcher);
    for (size_t i = 0; i < 6; ++i) {
      CountingSink& s = i < 4 ? sink : other;
      batcher.Submit({&points[i], 1}, {&out[i], 1}, {}, [&s] {
        std::lock_guard<std::mutex> lock(s.mutex);
        ++s.called_back;
      }, &s);
    }
  }  // the hold ends, then the batcher finishes what is queued: one batch of 6
  EXPECT_EQ(sink.flushes, std::vector<int>{4});
  EXPECT_EQ(other.flushes, std::vector<int>{2});

  BatchingEstimator alone(LoadModel(), BatchingOptions{}, nullptr);
  CountingSink here;
  alone.Submit({&points[6], 1}, {&out[6], 1}, {}, [&] { ++here.called_back; }, &here);
  EXPECT_EQ(here.flushes, std::vector<int>{1});
}

TEST(BatchingEstimator, WithBatchingOffSubmitCallsBackBeforeReturning) {
  const std::vector<Keypoints2D> points = Points(3);
  BatchingOptions options;
  options.enabled = false;
  BatchingEstimator batcher(LoadModel(), options, nullptr);
  std::vector<PoseEstimate> out(points.size());
  bool called_back = false;
  batcher.Submit(points, out, {}, [&] { called_back = true; });
  EXPECT_TRUE(called_back);
  for (const PoseEstimate& e : out) EXPECT_EQ(e.result, FrameResult::kOk);
}

}  // namespace
}  // namespace mocapnet::server
