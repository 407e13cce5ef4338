// mocapnet: the command-line tool. Each subcommand lives in its own
// function; options are parsed by the small Args helper below.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "mocapnet/bvh.h"
#include "mocapnet/keypoint_io.h"

namespace {

using namespace mocapnet;

const char* kUsage =
    "usage: mocapnet <command> [options]\n"
    "\n"
    "commands:\n"
    "  inspect FILE.bvh                      print a BVH file's joints, channels and frames\n"
    "  keypoints --from PATH --size W H      read 2D keypoints (OpenPose JSON file or directory,\n"
    "                                        MocapNET CSV) and print a per-frame summary\n"
    "\n"
    "  mocapnet <command> --help shows the command's options.\n";

int Fail(const Status& s) {
  std::fprintf(stderr, "mocapnet: %s\n", s.message().c_str());
  return 1;
}

int Inspect(const std::vector<std::string>& args) {
  if (args.size() != 1 || args[0] == "--help") {
    std::fprintf(args.size() == 1 ? stdout : stderr, "usage: mocapnet inspect FILE.bvh\n");
    return args.size() == 1 ? 0 : 2;
  }
  Result<Motion> m = ReadBvhFile(args[0]);
  if (!m.ok()) return Fail(m.status());
  const Armature& a = m->armature;
  int end_sites = 0;
  for (bool e : a.is_end_site) end_sites += e;
  std::printf("%s: %d joints + %d end sites, %d channels, %d frames at %.6f s (%.2f s)\n", args[0].c_str(),
              a.joint_count() - end_sites, end_sites, a.channel_count(), m->frame_count(), m->frame_time,
              m->frame_count() * m->frame_time);
  for (int j = 0; j < a.joint_count(); ++j) {
    if (a.is_end_site[j]) continue;
    int depth = 0;
    for (int p = a.parents[j]; p >= 0; p = a.parents[p]) ++depth;
    std::printf("%*s%s [%d channels]\n", 2 * depth, "", a.names[j].c_str(), a.channel_counts[j]);
  }
  return 0;
}

int Keypoints(const std::vector<std::string>& args) {
  std::string from;
  int width = 0, height = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--help") {
      std::printf("usage: mocapnet keypoints --from PATH --size W H\n");
      return 0;
    } else if (args[i] == "--from" && i + 1 < args.size()) {
      from = args[++i];
    } else if (args[i] == "--size" && i + 2 < args.size()) {
      width = std::atoi(args[i + 1].c_str());
      height = std::atoi(args[i + 2].c_str());
      i += 2;
    } else {
      std::fprintf(stderr, "mocapnet keypoints: unknown or incomplete option '%s'\n", args[i].c_str());
      return 2;
    }
  }
  if (from.empty() || width <= 0 || height <= 0) {
    std::fprintf(stderr, "mocapnet keypoints: --from PATH and --size W H (positive) are required\n");
    return 2;
  }
  Result<std::vector<KeypointFrame>> frames = ReadKeypoints(from, width, height);
  if (!frames.ok()) return Fail(frames.status());
  const Camera camera = Camera::ForFrame(width, height);
  int empty = 0;
  for (const KeypointFrame& f : *frames) {
    const int main = SelectMainPerson(f);
    if (main < 0) {
      ++empty;
      continue;
    }
    Result<Keypoints2D> k = ToInternal(f.people[main], camera, keypoints::kDefaultConfidenceThreshold,
                                       from + " frame " + std::to_string(f.frame_number));
    if (!k.ok()) return Fail(k.status());
    std::printf("frame %d: %zu people, main person %d sees %d of %d points\n", f.frame_number, f.people.size(),
                main, k->VisibleCount(), keypoints::kPointCount);
  }
  std::printf("%zu frames, %d without a person\n", frames->size(), empty);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string command = argv[1];
  const std::vector<std::string> args(argv + 2, argv + argc);
  if (command == "inspect") return Inspect(args);
  if (command == "keypoints") return Keypoints(args);
  std::fprintf(stderr, "mocapnet: unknown command '%s'\n%s", command.c_str(), kUsage);
  return 2;
}
