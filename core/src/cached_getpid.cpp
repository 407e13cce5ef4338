#include "mocapnet/cached_getpid.h"

#include <pthread.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>

namespace {

std::atomic<pid_t> cached{0};

void ForgetInChild() { cached.store(0, std::memory_order_relaxed); }

// Before main, so before any thread of the program can fork.
[[maybe_unused]] const int registered = pthread_atfork(nullptr, nullptr, ForgetInChild);

}  // namespace

extern "C" __attribute__((visibility("default"))) pid_t getpid() noexcept {
  pid_t pid = cached.load(std::memory_order_relaxed);
  if (pid == 0) {
    pid = static_cast<pid_t>(syscall(SYS_getpid));
    cached.store(pid, std::memory_order_relaxed);
  }
  return pid;
}

namespace mocapnet {

bool GetpidCached() { return cached.load(std::memory_order_relaxed) != 0; }

}  // namespace mocapnet
