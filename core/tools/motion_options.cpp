// The options every offline command uses to pick its BVH motion.
#include <sstream>

#include "commands.h"
#include "mocapnet/offline/dataset.h"
#include "mocapnet/offline/procedural.h"

namespace mocapnet::tools {

void AddMotionOptions(Args* args, const std::string& default_which) {
  args->Option("--bvh", 1, "", "comma-separated motion files: BVH (daz-friendly, cgspeed Motionbuilder- or\n"
              "3dsMax-friendly; retargeted on load) or CMU .amc (with <subject>.asf beside it)")
      .Option("--data", 1, "", "data root holding cmu/ and cmu_variants/ (e.g. ../shared/data)")
      .Option("--split", 1, "models/cmu-split.txt", "split list naming the train/validation files under --data")
      .Option("--which", 1, default_which, "which part of the split: train or validation")
      .Option("--stride", 1, "4", "keep every n-th frame of a 120 fps file (60 fps files: n/2)")
      .Option("--procedural", 1, "", "use N frames of a generated walking-in-place cycle instead of files");
}

Result<std::vector<std::string>> MotionFiles(const Args& args, const std::string& which_override) {
  if (args.Has("--bvh") + args.Has("--data") + args.Has("--procedural") != 1) {
    return Status::InvalidArgument("give one of --bvh FILES, --data ROOT (with --split) or --procedural N");
  }
  if (args.Has("--bvh")) {
    std::vector<std::string> files;
    std::stringstream list(args.Get("--bvh"));
    for (std::string f; std::getline(list, f, ',');) {
      if (!f.empty()) files.push_back(f);
    }
    if (files.empty()) return Status::InvalidArgument("--bvh: no file given");
    return files;
  }
  const std::string which = which_override.empty() ? args.Get("--which") : which_override;
  if (which != "train" && which != "validation") {
    return Status::InvalidArgument("--which must be train or validation, got '" + which + "'");
  }
  return ReadSplitList(args.Get("--split"), args.Get("--data"), which);
}

Result<PoseLibrary> LoadMotion(const Args& args, const std::string& which_override) {
  if (args.Has("--procedural") && !args.Has("--bvh") && !args.Has("--data")) {
    Result<int> frames = args.Integer("--procedural", 1, 1000000);
    if (!frames.ok()) return frames.status();
    return ProceduralWalkLibrary(*frames);
  }
  Result<std::vector<std::string>> files = MotionFiles(args, which_override);
  if (!files.ok()) return files.status();
  Result<int> stride = args.Integer("--stride", 1, 1000);
  if (!stride.ok()) return stride.status();
  LibraryOptions options;
  options.stride = *stride;
  return LoadPoseLibrary(*files, options);
}

}  // namespace mocapnet::tools
