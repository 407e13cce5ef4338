// mocapnet-client: remote conversion, live streaming and load testing
// against a mocapnet-server. Dispatches to one function per subcommand.
#include <signal.h>

#include <cstdio>
#include <cstring>

#include "cli.h"

namespace {

const char* kUsage =
    "usage: mocapnet-client <command> [options]\n"
    "\n"
    "commands:\n"
    "  convert    keypoint files -> BVH file, estimated by a server (HTTP or ZeroMQ)\n"
    "  stream     play keypoint frames at a frame rate into a streaming session, save the BVH\n"
    "  loadtest   throughput and latency of a server under concurrent load\n"
    "\n"
    "'mocapnet-client <command> --help' lists a command's options.\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace mocapnet::client::cli;
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  signal(SIGPIPE, SIG_IGN);  // a server that hangs up is an error reply, not a reason to die
  const std::string command = argv[1];
  const std::vector<std::string> args(argv + 2, argv + argc);
  if (command == "convert") return RunConvert(args);
  if (command == "stream") return RunStream(args);
  if (command == "loadtest") return RunLoadTest(args);
  std::fprintf(stderr, "mocapnet-client: unknown command '%s'\n%s", command.c_str(), kUsage);
  return 2;
}
