// getpid() without a system call, for the server and the client executables.
//
// glibc stopped caching the process id (2.25), so every getpid() is a system
// call, and libzmq calls it on every signal between its threads (its fork
// check in signaler.cpp: about 11 calls per request on each side of a
// single-frame ZeroMQ round trip), at about 1.4 µs each in the VM this is
// developed on (a paravirtualised kernel, where every system call is costly).
// The object library mocapnet_cached_getpid, linked into an executable,
// defines getpid() there: the dynamic linker binds libzmq's calls (and every
// other library's) to it. It asks the kernel once and keeps the answer; a
// fork() clears it in the child (pthread_atfork), so a child gets its own id.
// Not for vfork() children that call getpid() before exec (none here).
//
// Thread safety: getpid() may be called from any thread.
#pragma once

namespace mocapnet {

// Whether getpid() has asked the kernel since the process (or its fork) began:
// the cached getpid is the one this program calls (tests).
bool GetpidCached();

}  // namespace mocapnet
