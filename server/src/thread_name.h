// NameThisThread: the name top -H, perf, gdb and /proc/<pid>/task/*/comm
// show for the calling thread, so that a profile of the server tells its
// threads apart (every server thread is named "mn-<role>").
//
// Linux keeps 15 bytes of a name; longer names are cut. Thread safety: names
// the calling thread only.
#pragma once

#include <pthread.h>

#include <string>
#include <string_view>

namespace mocapnet::server {

inline void NameThisThread(std::string_view name) {
  const std::string kept(name.substr(0, 15));
  pthread_setname_np(pthread_self(), kept.c_str());
}

}  // namespace mocapnet::server
