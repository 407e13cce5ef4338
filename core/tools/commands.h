// The mocapnet subcommands; each takes the arguments after its name and
// returns the process exit code (0 ok, 1 failure, 2 usage error).
#pragma once

#include <string>
#include <vector>

#include "args.h"
#include "mocapnet/status.h"

namespace mocapnet::tools {

int RunInspect(const std::vector<std::string>& argv);
int RunKeypoints(const std::vector<std::string>& argv);
int RunSynth(const std::vector<std::string>& argv);
int RunTrain(const std::vector<std::string>& argv);
int RunConvert(const std::vector<std::string>& argv);
int RunBench(const std::vector<std::string>& argv);
int RunEval(const std::vector<std::string>& argv);
int RunTrackEval(const std::vector<std::string>& argv);
int RunRetarget(const std::vector<std::string>& argv);
int RunLimits(const std::vector<std::string>& argv);

// Prints "mocapnet <command>: <message>" and returns 1.
int Fail(const std::string& command, const Status& status);
// Parses `argv` into `args`; returns -1 to continue, else the exit code.
int ParseOrExit(const std::string& command, Args* args, const std::vector<std::string>& argv);

}  // namespace mocapnet::tools

namespace mocapnet {
struct PoseLibrary;
}

namespace mocapnet::tools {
// Options that choose motion files: --bvh FILES, or --data ROOT with --split
// LIST and --which train|validation; plus --stride.
void AddMotionOptions(Args* args, const std::string& default_which);
// which_override, if set, replaces --which (e.g. "validation" for a trainer).
Result<std::vector<std::string>> MotionFiles(const Args& args, const std::string& which_override = "");
Result<PoseLibrary> LoadMotion(const Args& args, const std::string& which_override = "");
}  // namespace mocapnet::tools
