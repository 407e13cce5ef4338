// mocapnet synth: render BVH motion into OpenPose files, as the training
// generator sees it, with the ground truth beside them.
#include <cstdio>
#include <filesystem>

#include "commands.h"
#include "input_options.h"
#include "mocapnet/keypoint_io.h"
#include "mocapnet/openpose_json.h"
#include "mocapnet/openpose_names.h"
#include "mocapnet/kinematics.h"
#include "mocapnet/offline/dataset.h"
#include "mocapnet/offline/scenes.h"

namespace mocapnet::tools {

namespace {

Result<OrientationClass> ClassByName(const std::string& name) {
  if (name == "A") return ClassA();
  if (name == "B" || name == "back") return HeadingSectors(2)[0];
  if (name == "C" || name == "front") return HeadingSectors(2)[1];
  return Status::InvalidArgument("--class must be A, B (back) or C (front), got '" + name + "'");
}

// Writes one OpenPose file per sample and, at the end, the ground truth.
class SampleWriter {
 public:
  SampleWriter(std::string dir, int count) : dir_(std::move(dir)) {
    truth_.armature = CanonicalArmature();
    truth_.frames.resize(count, canonical::kChannelCount);
  }
  Status Open() {
    std::error_code ec;
    std::filesystem::create_directories(dir_, ec);
    return ec ? Status::IoError(dir_ + ": cannot create directory") : Status::Ok();
  }
  Status Add(const Sample& s, const Camera& camera) {
    MOCAPNET_RETURN_IF_ERROR(WriteFileAtomically(dir_ + "/" + OpenPoseFileName("sample", written_), FormatOpenPoseJson({ToBody25(s.keypoints, camera)})));
    for (int c = 0; c < canonical::kChannelCount; ++c) truth_.frames(written_, c) = s.target[c];
    ++written_;
    return Status::Ok();
  }
  int written() const { return written_; }
  Status Finish() { return WriteBvhFile(dir_ + "/ground_truth.bvh", truth_); }

 private:
  std::string dir_;
  Motion truth_;
  int written_ = 0;
};

Status WriteSamples(const SampleGenerator& gen, int count, const std::string& dir) {
  SampleWriter out(dir, count);
  MOCAPNET_RETURN_IF_ERROR(out.Open());
  Sample s;
  for (std::int64_t index = 0; out.written() < count && index < 100LL * count; ++index) {
    if (gen.Generate(0, index, &s)) MOCAPNET_RETURN_IF_ERROR(out.Add(s, gen.options().camera));
  }
  if (out.written() < count) return Status::InvalidArgument("could not place enough poses in the frame");
  return out.Finish();
}

// Consecutive poses seen by one fixed camera: the clip's first frame is put
// 4 m in front of the camera, turned by `heading` about the vertical axis;
// later frames keep their own root motion relative to the first.
// With a camera mount the clip stands on the floor instead: its own
// heights, lifted or lowered so its lowest sole (floor.h) touches Y = 0, its
// first root 4 m ahead along the floor, and the camera above the world
// origin sees it through ToCameraFrame (floor.h); ground_truth.bvh is what
// the camera sees, ground_truth-world.bvh the motion upright on its floor.
Status WriteSequence(const SampleGenerator& gen, const PoseLibrary& library, int count, double heading,
                     const std::string& dir, bool realism, std::uint64_t seed, const std::optional<CameraMount>& mount) {
  SampleWriter out(dir, count);
  MOCAPNET_RETURN_IF_ERROR(out.Open());
  const Camera& camera = gen.options().camera;
  const Eigen::Vector3d anchor =
      mount ? Eigen::Vector3d(0, 0, 4000.0) : CameraToWorld(camera.BackProject(camera.cx, camera.cy, 4000.0));
  const Eigen::Matrix3d turn = AxisRotation(ChannelType::kYrotation, heading);
  Motion placed;
  placed.armature = CanonicalArmature();
  placed.frame_time = library.clip_pose_interval.empty() ? 1.0 / 30 : library.clip_pose_interval[0];
  placed.frames.resize(count, canonical::kChannelCount);
  for (int f = 0; f < count; ++f) {
    const int pose = f % library.pose_count();
    double* row = placed.frames.row(f).data();
    for (int c = 0; c < canonical::kChannelCount; ++c) row[c] = library.poses(pose, c);
    Eigen::Vector3d moved = library.poses.row(pose).head<3>().transpose() - library.poses.row(0).head<3>().transpose();
    if (mount) moved.y() = library.poses(pose, 1);  // on the floor: heights are the clip's own
    const Eigen::Vector3d root = anchor + turn * moved;
    for (int c = 0; c < 3; ++c) row[c] = root[c];
    TurnRootAboutVertical(heading, row);
  }
  Motion seen = placed;
  if (mount) {
    const FootTrack feet = TrackFeet(placed, Eigen::Vector3d::UnitY(), 0.0, 1.0 / placed.frame_time);
    double lowest = 1e300;
    for (const auto& h : feet.height_mm) lowest = std::min({lowest, h[0], h[1]});
    placed.frames.col(1).array() -= lowest;
    seen = ToCameraFrame(placed, *mount);
  }
  offline::Random rng = offline::Random::FromSeed(seed);
  Sample s;
  for (int f = 0; f < count; ++f) {
    if (!gen.Render(seen.frames.row(f).data(), &s, &rng, false, realism)) {
      return Status::InvalidArgument("frame " + std::to_string(f) + " leaves the image");
    }
    MOCAPNET_RETURN_IF_ERROR(out.Add(s, camera));
  }
  if (mount) MOCAPNET_RETURN_IF_ERROR(WriteBvhFile(dir + "/ground_truth-world.bvh", placed));
  return out.Finish();
}

// --scene: the scene's frames as OpenPose files (the detector's view), and
// per performer its ground truth as DIR/ground_truth-<p>.bvh.
Status WriteScene(const PoseLibrary& library, int people, const SceneOptions& options, const std::string& dir) {
  const int clips = static_cast<int>(library.clip_first_pose.size());
  std::vector<int> chosen;
  for (int p = 0; p < people; ++p) chosen.push_back(p % clips);
  Result<Scene> scene = RenderScene(library, chosen, options);
  if (!scene.ok()) return scene.status();
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::IoError(dir + ": cannot create directory");
  for (const KeypointFrame& frame : scene->frames) {
    MOCAPNET_RETURN_IF_ERROR(WriteFileAtomically(dir + "/" + OpenPoseFileName("scene", frame.frame_number), FormatOpenPoseJson(frame.people)));
  }
  for (int p = 0; p < people; ++p) {
    Motion truth;
    truth.armature = CanonicalArmature();
    truth.frames = scene->truth[p];
    MOCAPNET_RETURN_IF_ERROR(WriteBvhFile(dir + "/ground_truth-" + std::to_string(p) + ".bvh", truth));
  }
  return Status::Ok();
}

}  // namespace

int RunSynth(const std::vector<std::string>& argv) {
  Args args("mocapnet synth (--bvh FILES | --data ROOT) -o DIR [options]",
            "Writes --count samples of the motion, randomized and projected as the training generator does,\n"
            "as OpenPose BODY25 JSON files DIR/sample_<n>_keypoints.json (hands included) and the ground\n"
            "truth as DIR/ground_truth.bvh (canonical armature, one frame per sample, in mm).");
  AddMotionOptions(&args, "validation");
  args.Option("-o", 1, "", "output directory")
      .Option("--count", 1, "10", "number of samples")
      .Option("--class", 1, "A", "orientation class: A (any heading), B (back) or C (front)")
      .Option("--size", 2, "1920 1080", "frame width and height in pixels (default camera for that size)")
      .Option("--seed", 1, "1", "random seed")
      .Option("--heading", 1, "", "instead of --class: every sample upright at this heading ry, degrees\n"
              "                          (0 = back to the camera, 180 = facing it)")
      .Option("--noisy", 0, "", "add the training generator's pixel noise and joint dropping")
      .Option("--sequence", 0, "", "consecutive frames seen by one fixed camera (4 m ahead, turned by\n"
              "                          --heading, default 180 = facing the camera) instead of random samples")
      .Option("--scene", 1, "", "instead: --count frames of --people performers (clip p of the motion each),\n"
              "                          apart or crossing in front of each other, detector order shuffled\n"
              "                          (offline/scenes.h); truth in DIR/ground_truth-<p>.bvh")
      .Option("--people", 1, "2", "with --scene: number of performers (1 to 3)")
      .Option("--ids", 0, "", "with --scene: give each performer a detector person_id (100 + p)");
  AddCameraOptions(&args, false);
  AddCameraMountOptions(&args);
  if (int code = ParseOrExit("synth", &args, argv); code >= 0) return code;
  if (!args.Has("-o")) return Fail("synth", Status::InvalidArgument("-o DIR is required"));
  Result<int> count = args.Integer("--count", 1, 1000000);
  Result<int> width = args.Integer("--size", 16, kMaxFrameSide, 0), height = args.Integer("--size", 16, kMaxFrameSide, 1);
  Result<int> seed = args.Integer("--seed", 0, 2147483647);
  Result<OrientationClass> orientation = ClassByName(args.Get("--class"));
  if (args.Has("--heading")) {
    Result<double> heading = args.Number("--heading", -360, 360);
    if (!heading.ok()) return Fail("synth", heading.status());
    orientation = OrientationClass{"fixed", WrapDegrees(*heading), 0.0, 0.0, 0.0};
  }
  for (const Status& s : {count.status(), width.status(), height.status(), seed.status(), orientation.status()}) {
    if (!s.ok()) return Fail("synth", s);
  }
  Result<PoseLibrary> library = LoadMotion(args);
  if (!library.ok()) return Fail("synth", library.status());
  GeneratorOptions options;
  Result<Camera> camera = ReadCameraOptions(args, *width, *height);
  if (!camera.ok()) return Fail("synth", camera.status());
  options.camera = *camera;
  options.seed = static_cast<std::uint64_t>(*seed);
  if (!args.Has("--noisy")) {
    options.max_noise_pixels = 0;
    options.drop_probability = 0;
  }
  SampleGenerator gen(&*library, options, *orientation, 0);
  const std::string dir = args.Get("-o");
  if (args.Has("--scene")) {
    const std::string layout = args.Get("--scene");
    Result<int> people = args.Integer("--people", 1, kMaxScenePeople);
    if (!people.ok()) return Fail("synth", people.status());
    if (layout != "apart" && layout != "crossing") {
      return Fail("synth", Status::InvalidArgument("--scene must be apart or crossing, got '" + layout + "'"));
    }
    SceneOptions scene;
    scene.layout = layout == "apart" ? SceneLayout::kApart : SceneLayout::kCrossing;
    scene.frames = *count;
    scene.detector_ids = args.Has("--ids");
    scene.seed = options.seed;
    scene.camera = options.camera;
    if (Status s = WriteScene(*library, *people, scene, dir); !s.ok()) return Fail("synth", s);
    std::printf("wrote %d frames of %d performers (%s) to %s (keypoints JSON + ground_truth-<p>.bvh)\n", *count,
                *people, layout.c_str(), dir.c_str());
    return 0;
  } else if (args.Has("--sequence")) {
    Result<double> heading = args.Has("--heading") ? args.Number("--heading", -360, 360) : Result<double>(180.0);
    if (!heading.ok()) return Fail("synth", heading.status());
    Result<std::optional<CameraMount>> mount = ReadCameraMount(args);
    if (!mount.ok()) return Fail("synth", mount.status());
    if (Status s = WriteSequence(gen, *library, *count, *heading, dir, args.Has("--noisy"), options.seed, *mount);
        !s.ok()) {
      return Fail("synth", s);
    }
  } else if (Status s = WriteSamples(gen, *count, dir); !s.ok()) {
    return Fail("synth", s);
  }
  std::printf("wrote %d samples of %d poses to %s (keypoints JSON + ground_truth.bvh)\n", *count,
              library->pose_count(), dir.c_str());
  return 0;
}

}  // namespace mocapnet::tools
