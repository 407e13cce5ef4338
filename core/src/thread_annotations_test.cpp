#include "mocapnet/thread_annotations.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

namespace mocapnet {
namespace {

struct Mailbox {
  Mutex mutex;
  CondVar changed;
  int letters GUARDED_BY(mutex) = 0;
};

// Whether another thread can take `mutex` now (and gives it back at once).
bool FreeForAnotherThread(Mutex& mutex) {
  bool taken = false;
  std::thread([&] {
    if (!mutex.TryLock()) return;
    taken = true;
    mutex.Unlock();
  }).join();
  return taken;
}

TEST(Mutex, ALockedMutexIsNotTakenByAnotherThreadUntilItIsGivenBack) {
  Mutex mutex;
  MutexLock lock(&mutex);
  EXPECT_FALSE(FreeForAnotherThread(mutex));
  lock.Unlock();
  EXPECT_TRUE(FreeForAnotherThread(mutex));
  lock.Lock();  // the destructor gives it back
  EXPECT_FALSE(FreeForAnotherThread(mutex));
}

TEST(CondVar, AWaiterWakesToTheChangeMadeUnderTheMutex) {
  Mailbox box;
  std::thread postman([&] {
    MutexLock lock(&box.mutex);
    ++box.letters;
    box.changed.SignalAll();
  });
  {
    MutexLock lock(&box.mutex);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (box.letters == 0) {
      if (!box.changed.WaitUntil(&box.mutex, deadline)) break;
    }
    EXPECT_EQ(box.letters, 1);
  }
  postman.join();
}

TEST(CondVar, AWaitUntilAPassedDeadlineSaysSoAndHoldsTheMutexAgain) {
  Mailbox box;
  MutexLock lock(&box.mutex);
  EXPECT_FALSE(box.changed.WaitUntil(&box.mutex, std::chrono::steady_clock::now() - std::chrono::seconds(1)));
  box.letters = 2;  // held again: the analysis and the mutex agree
  EXPECT_FALSE(FreeForAnotherThread(box.mutex));
}

}  // namespace
}  // namespace mocapnet
