// mocapnet inspect / keypoints: look at input files.
#include <cstdio>

#include "commands.h"
#include "input_options.h"
#include "mocapnet/bvh.h"
#include "mocapnet/keypoint_io.h"

namespace mocapnet::tools {

int RunInspect(const std::vector<std::string>& argv) {
  Args args("mocapnet inspect FILE.bvh", "Prints a BVH file's hierarchy, channel count and frames.");
  args.AllowPositional(1);
  if (int code = ParseOrExit("inspect", &args, argv); code >= 0) return code;
  if (args.positional().size() != 1) return Fail("inspect", Status::InvalidArgument("expected one BVH file"));
  const std::string& path = args.positional()[0];
  Result<Motion> m = ReadBvhFile(path);
  if (!m.ok()) return Fail("inspect", m.status());
  const Armature& a = m->armature;
  int end_sites = 0;
  for (bool e : a.is_end_site) end_sites += e;
  std::printf("%s: %d joints + %d end sites, %d channels, %d frames at %.6f s (%.2f s)\n", path.c_str(),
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

int RunKeypoints(const std::vector<std::string>& argv) {
  Args args("mocapnet keypoints --from PATH --size W H",
            "Reads 2D keypoints and prints, per frame, how many people were found and how many of the\n"
            "57 internal points the main person shows.");
  args.Option("--from", 1, "", "OpenPose JSON file or folder, MMPose predictions JSON, or MocapNET CSV")
      .Option("--size", 2, "", "frame width and height in pixels");
  AddCoordinatesOption(&args);
  AddCameraOptions(&args, true);
  if (int code = ParseOrExit("keypoints", &args, argv); code >= 0) return code;
  if (!args.Has("--from") || !args.Has("--size")) {
    return Fail("keypoints", Status::InvalidArgument("--from and --size are required"));
  }
  Result<int> width = args.Integer("--size", 1, kMaxFrameSide, 0), height = args.Integer("--size", 1, kMaxFrameSide, 1);
  if (!width.ok()) return Fail("keypoints", width.status());
  if (!height.ok()) return Fail("keypoints", height.status());
  Result<Coordinates> coordinates = ReadCoordinatesOption(args);
  if (!coordinates.ok()) return Fail("keypoints", coordinates.status());
  Result<Camera> camera = ReadCameraOptions(args, *width, *height);
  if (!camera.ok()) return Fail("keypoints", camera.status());
  const std::string from = args.Get("--from");
  Result<KeypointInput> input = ReadKeypoints(from, {*width, *height, *coordinates});
  if (!input.ok()) return Fail("keypoints", input.status());
  int empty = 0;
  for (const KeypointFrame& f : input->frames) {
    const int main = SelectMainPerson(f);
    if (main < 0) {
      ++empty;
      std::printf("frame %d: no person\n", f.frame_number);
      continue;
    }
    Result<Keypoints2D> k = ToInternal(f.people[main], *camera, keypoints::kDefaultConfidenceThreshold,
                                       from + " frame " + std::to_string(f.frame_number));
    if (!k.ok()) return Fail("keypoints", k.status());
    std::printf("frame %d: %zu people, main person %d (%s) shows %d of %d points\n", f.frame_number,
                f.people.size(), main, std::string(KeypointFormatName(f.people[main].format)).c_str(),
                k->VisibleCount(), keypoints::kPointCount);
  }
  std::printf("%zu frames, %d without a person; coordinates %s\n", input->frames.size(), empty,
              std::string(CoordinatesName(input->coordinates)).c_str());
  return 0;
}

}  // namespace mocapnet::tools
