#include "mocapnet/cached_getpid.h"

#include <dlfcn.h>
#include <gtest/gtest.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

namespace mocapnet {
namespace {

// The getpid() a library finds by name (as libzmq's calls do) is this
// program's, and it keeps what the kernel said.
TEST(CachedGetpid, LibrariesFindThisProgramsGetpidWhichCachesTheKernelsAnswer) {
  EXPECT_EQ(dlsym(RTLD_DEFAULT, "getpid"), reinterpret_cast<void*>(&getpid));
  EXPECT_EQ(getpid(), static_cast<pid_t>(syscall(SYS_getpid)));
  EXPECT_TRUE(GetpidCached());
  EXPECT_EQ(getpid(), static_cast<pid_t>(syscall(SYS_getpid)));
}

// A forked child gets its own id, not its parent's cached one.
TEST(CachedGetpid, AForkedChildGetsItsOwnId) {
  const pid_t parent = getpid();
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) _exit(getpid() == static_cast<pid_t>(syscall(SYS_getpid)) && getpid() != parent ? 0 : 1);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the child's getpid() was not its own id";
  EXPECT_EQ(getpid(), parent);
}

}  // namespace
}  // namespace mocapnet
