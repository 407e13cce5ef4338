// mocapnet: the command-line tool. Dispatches to one function per subcommand.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "commands.h"

namespace {

const char* kUsage =
    "usage: mocapnet <command> [options]\n"
    "\n"
    "commands:\n"
    "  convert              2D keypoints (OpenPose JSON file or folder, MMPose JSON, MocapNET CSV) -> BVH file\n"
    "  eval                 accuracy (MPJPE-PA) on held-out BVH motion, with baselines\n"
    "  track-eval           several performers in one stream: identity switches, accuracy, speed\n"
    "  bench                estimator speed per lambda: single-frame latency, batched throughput\n"
    "  inspect FILE.bvh     print a BVH file's joints, channels and frames\n"
    "  retarget             CMU motion of another skeleton convention (cgspeed MB/3dsMax BVH, ASF/AMC)\n"
    "                       -> canonical BVH, or its agreement with another copy of the trial\n"
    "  limits               per-channel ranges of the training motion: the refinement's bounds\n"
    "  keypoints            read 2D keypoints (OpenPose JSON file or folder, MMPose JSON, MocapNET CSV) and summarize them\n"
    "  synth                render training-style samples of BVH motion as OpenPose BODY25 JSON files\n"
    "                       plus the ground-truth BVH\n"
    "  train                train the ensembles of one lambda from BVH motion (resumable)\n"
    "\n"
    "'mocapnet <command> --help' lists a command's options.\n";

}  // namespace

namespace mocapnet::tools {

int Fail(const std::string& command, const Status& status) {
  std::fprintf(stderr, "mocapnet %s: %s\n", command.c_str(), status.message().c_str());
  return 1;
}

int ParseOrExit(const std::string& command, Args* args, const std::vector<std::string>& argv) {
  return args->ParseOrExit("mocapnet " + command, argv);
}

}  // namespace mocapnet::tools

int main(int argc, char** argv) {
  using namespace mocapnet::tools;
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string command = argv[1];
  const std::vector<std::string> args(argv + 2, argv + argc);
  if (command == "inspect") return RunInspect(args);
  if (command == "keypoints") return RunKeypoints(args);
  if (command == "synth") return RunSynth(args);
  if (command == "train") return RunTrain(args);
  if (command == "convert") return RunConvert(args);
  if (command == "bench") return RunBench(args);
  if (command == "eval") return RunEval(args);
  if (command == "track-eval") return RunTrackEval(args);
  if (command == "retarget") return RunRetarget(args);
  if (command == "limits") return RunLimits(args);
  std::fprintf(stderr, "mocapnet: unknown command '%s'\n%s", command.c_str(), kUsage);
  return 2;
}
