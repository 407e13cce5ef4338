// mocapnet track-eval: several performers in one stream (offline/scenes.h):
// identity switches, accuracy against converting each performer alone,
// and speed, per scene.
#include <cstdio>
#include <sstream>

#include "commands.h"
#include "model_options.h"
#include "mocapnet/offline/scenes.h"
#include "temporal_options.h"

namespace mocapnet::tools {

namespace {

// "2,3" -> {2, 3}, each in [1, kMaxScenePeople].
Result<std::vector<int>> PeopleCounts(const std::string& text) {
  std::vector<int> out;
  std::stringstream list(text);
  for (std::string item; std::getline(list, item, ',');) {
    if (item.size() != 1 || item[0] < '1' || item[0] > '0' + kMaxScenePeople) {
      return Status::InvalidArgument("--people: '" + item + "' is not a count of 1 to " +
                                     std::to_string(kMaxScenePeople) + " performers");
    }
    out.push_back(item[0] - '0');
  }
  if (out.empty()) return Status::InvalidArgument("--people: no count given");
  return out;
}

Result<std::vector<SceneLayout>> Layouts(const std::string& text) {
  std::vector<SceneLayout> out;
  std::stringstream list(text);
  for (std::string item; std::getline(list, item, ',');) {
    if (item == "apart") {
      out.push_back(SceneLayout::kApart);
    } else if (item == "crossing") {
      out.push_back(SceneLayout::kCrossing);
    } else {
      return Status::InvalidArgument("--layouts: '" + item + "' is not apart or crossing");
    }
  }
  if (out.empty()) return Status::InvalidArgument("--layouts: no layout given");
  return out;
}

}  // namespace

int RunTrackEval(const std::vector<std::string>& argv) {
  Args args("mocapnet track-eval (--data ROOT | --bvh FILES | --procedural N) [options]",
            "Renders scenes of 2 or 3 performers (validation clips, one per performer) seen by one camera,\n"
            "apart or crossing in front of each other, detector order shuffled every frame, without and with\n"
            "detector ids, converts them with tracking (--people all and main), and reports per performer\n"
            "identity switches, MPJPE-PA against converting that performer alone, main-output switches and\n"
            "person-frames/s (offline/scenes.h).");
  AddMotionOptions(&args, "validation");
  args.Option("--frames", 1, "200", "frames per scene")
      .Option("--people", 1, "2,3", "comma-separated performer counts")
      .Option("--layouts", 1, "apart,crossing", "comma-separated layouts: apart, crossing")
      .Option("--noise", 1, "0", "pixel noise sigma per 1920 px")
      .Option("--fps", 1, NumberText(kDefaultFps), "frame rate")
      .Option("--seed", 1, "1", "random seed (headings, noise, detector order)");
  AddModelOptions(&args);
  AddTemporalOptions(&args, FilterMode::kOffline);
  if (int code = ParseOrExit("track-eval", &args, argv); code >= 0) return code;
  Result<int> frames = args.Integer("--frames", 2, 100000), seed = args.Integer("--seed", 0, 2147483647);
  Result<double> noise = args.Number("--noise", 0, 100), fps = args.Number("--fps", kMinFps, kMaxFps);
  Result<std::vector<int>> counts = PeopleCounts(args.Get("--people"));
  Result<std::vector<SceneLayout>> layouts = Layouts(args.Get("--layouts"));
  Result<TemporalOptions> temporal = ParseTemporalOptions(args, FilterMode::kOffline);
  for (const Status& s : {frames.status(), seed.status(), noise.status(), fps.status(), counts.status(),
                          layouts.status(), temporal.status()}) {
    if (!s.ok()) return Fail("track-eval", s);
  }
  Result<PoseLibrary> library = LoadMotion(args);
  if (!library.ok()) return Fail("track-eval", library.status());
  Result<std::shared_ptr<const PoseModel>> model = LoadModel(args);
  if (!model.ok()) return Fail("track-eval", model.status());
  const Estimator estimator(*model);
  const int clips = static_cast<int>(library->clip_first_pose.size());
  std::vector<SceneScores> rows;
  int scene_index = 0;
  for (int people : *counts) {
    for (SceneLayout layout : *layouts) {
      for (bool ids : {false, true}) {
        SceneOptions o;
        o.layout = layout;
        o.frames = *frames;
        o.detector_ids = ids;
        o.noise_pixels = *noise;
        o.seed = static_cast<std::uint64_t>(*seed) + scene_index / 2;  // ids on and off: the same scene
        std::vector<int> chosen;  // different clips per scene and performer
        for (int p = 0; p < people; ++p) chosen.push_back((scene_index / 2 * kMaxScenePeople + p) % clips);
        ++scene_index;
        Result<Scene> scene = RenderScene(*library, chosen, o);
        if (!scene.ok()) return Fail("track-eval", scene.status());
        Result<SceneScores> scores = EvaluateScene(estimator, *scene, *temporal, TrackerOptions{}, *fps);
        if (!scores.ok()) return Fail("track-eval", scores.status());
        scores->name = std::to_string(people) + " " + SceneLayoutName(layout) + (ids ? ", ids" : ", no ids");
        rows.push_back(*scores);
      }
    }
  }
  std::printf("lambda %.1f, %d frames per scene, noise %.1f px, %d clips; temporal: %s\n\n", (*model)->lambda(),
              *frames, *noise, clips, DescribeTemporalOptions(*temporal).c_str());
  std::fputs(FormatSceneMarkdown(rows).c_str(), stdout);
  return 0;
}

}  // namespace mocapnet::tools
