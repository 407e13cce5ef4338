#include "mocapnet/offline/thread_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

namespace mocapnet::offline {
namespace {

TEST(ThreadPoolTest, RunCallsEveryIndexOnceAndReturnsWhenAllHaveFinished) {
  for (int size : {1, 2, 5}) {
    ThreadPool pool(size);
    EXPECT_EQ(pool.size(), size);
    for (int round = 0; round < 50; ++round) {
      std::vector<std::atomic<int>> calls(size);
      pool.Run([&](int i) { calls[i].fetch_add(1); });
      // Run has returned: every index ran exactly once in this round.
      for (int i = 0; i < size; ++i) ASSERT_EQ(calls[i].load(), 1) << "size " << size << " index " << i;
    }
  }
}

TEST(ThreadPoolTest, IndexZeroRunsOnTheCallingThread) {
  ThreadPool pool(3);
  std::thread::id zero, others[2];
  pool.Run([&](int i) {
    if (i == 0) zero = std::this_thread::get_id();
    else others[i - 1] = std::this_thread::get_id();
  });
  EXPECT_EQ(zero, std::this_thread::get_id());
  EXPECT_NE(others[0], std::this_thread::get_id());
  EXPECT_NE(others[1], std::this_thread::get_id());
  EXPECT_NE(others[0], others[1]);
}

}  // namespace
}  // namespace mocapnet::offline
