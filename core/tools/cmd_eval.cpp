// mocapnet eval: accuracy on held-out motion (see offline/evaluate.h).
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "commands.h"
#include "input_options.h"
#include "model_options.h"
#include "mocapnet/offline/evaluate.h"
#include "mocapnet/offline/sequence_evaluate.h"
#include "refine_options.h"
#include "temporal_options.h"

namespace mocapnet::tools {

namespace {

// Every canonical BVH file under `dir` (others are skipped with a note).
Result<std::vector<std::string>> CanonicalFilesUnder(const std::string& dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return Status::NotFound(dir + ": not a directory");
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir, ec)) {
    if (e.path().extension() != ".bvh") continue;
    Result<Motion> m = ReadBvhFile(e.path().string());
    if (m.ok() && m->armature.channel_count() == canonical::kChannelCount &&
        m->armature.names == CanonicalArmature().names) {
      files.push_back(e.path().string());
    } else {
      std::fprintf(stderr, "mocapnet eval: skipping %s (not the canonical armature)\n", e.path().c_str());
    }
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) return Status::NotFound(dir + ": no canonical BVH files");
  return files;
}

int RunSequence(const Args& args, const Estimator& estimator, const std::vector<std::string>& files,
                const EvaluationOptions& frames, const std::string& format) {
  SequenceEvaluationOptions o;
  o.refiner = frames.refiner;
  o.noise_pixels = frames.noise_pixels;
  o.stride = frames.stride;
  o.seed = frames.seed;
  o.limit_frames = frames.limit_frames;
  o.layout = frames.layout;
  o.generator.camera = frames.generator.camera;
  Result<double> joint_drop = args.Number("--joint-drop", 0, 1), frame_drop = args.Number("--frame-drop", 0, 1);
  Result<TemporalOptions> temporal = ParseTemporalOptions(args, FilterMode::kCausal);
  for (const Status& s : {joint_drop.status(), frame_drop.status(), temporal.status()}) {
    if (!s.ok()) return Fail("eval", s);
  }
  o.joint_drop_probability = *joint_drop;
  o.frame_drop_probability = *frame_drop;
  o.temporal = *temporal;
  Result<std::optional<CameraMount>> mount = ReadCameraMount(args);
  if (!mount.ok()) return Fail("eval", mount.status());
  o.mount = *mount;
  if (args.Has("--floor")) {
    const std::string v = args.Get("--floor");
    if (v != "on" && v != "off") return Fail("eval", Status::InvalidArgument("--floor must be on or off, got '" + v.substr(0, 40) + "'"));
    o.floor = v == "on";
    if (!o.mount) o.mount = CameraMount{0, 0, 1500};
  }
  Result<SequenceReport> report = RunSequenceEvaluation(estimator, files, o);
  if (!report.ok()) return Fail("eval", report.status());
  const std::string text = format == "json" ? FormatSequenceJson(*report) : FormatSequenceMarkdown(*report);
  std::fputs(text.c_str(), stdout);
  return 0;
}

// The S of --render-proportions random:S, in (0, 0.5].
Result<double> ParseSpread(const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !(v > 0 && v <= 0.5)) {
    return Status::InvalidArgument("random:S needs a spread S in (0, 0.5], got '" + text.substr(0, 40) + "'");
  }
  return v;
}

}  // namespace

int RunEval(const std::vector<std::string>& argv) {
  Args args("mocapnet eval (--data DIR [--split LIST] | --bvh FILES) [options]",
            "Places every stride-th frame of each file with a random camera as the training generator does\n"
            "(seeded, any heading, self-occlusion on), projects it, adds pixel noise, estimates, and reports\n"
            "MPJPE after Procrustes alignment and root-aligned MPJPE over 15 body joints, per file, per\n"
            "noise level and overall, with the mean-pose and nearest-neighbour baselines on the same frames.\n"
            "With --split, DIR is the data root, the split's validation files are evaluated and its\n"
            "training files feed the baselines; without it every canonical BVH file under DIR is\n"
            "evaluated and baselines need --baseline-split.\n"
            "With --sequence, each file is instead one video: consecutive frames (every stride-th, at the clip's\n"
            "true frame rate) seen by one random fixed camera, with pixel noise, dropped joints and dropped\n"
            "frames, scored per temporal setting (per frame, hysteresis, causal, offline) for MPJPE-PA, jitter,\n"
            "front/back flips and lag (see offline/sequence_evaluate.h).");
  args.Option("--data", 1, "", "folder of BVH files, or the data root with --split")
      .Option("--bvh", 1, "", "comma-separated BVH files instead of --data")
      .Option("--split", 1, "", "split list (e.g. models/cmu-split.txt)")
      .Option("--baseline-split", 1, "", "split list whose training files (under --baseline-data) feed the baselines")
      .Option("--baseline-data", 1, "", "data root for --baseline-split")
      .Option("--no-baselines", 0, "", "skip the baselines")
      .Option("--oracle", 0, "", "also score the ground truth itself (must be 0 mm: checks the scoring)")
      .Option("--noise", 1, "0", "comma-separated pixel noise sigmas (per 1920 px), e.g. 0,5,10,15,20")
      .Option("--stride", 1, "8", "take every n-th frame of a 120 fps file")
      .Option("--seed", 1, "1", "random seed of the camera placements and noise")
      .Option("--limit-frames", 1, "0", "at most this many frames per file (0 = all)")
      .Option("--format", 1, "md", "md (Markdown for people) or json (for scripts)")
      .Option("--sequence", 0, "", "evaluate whole clips as videos through the temporal filters")
      .Option("--joint-drop", 1, "0.05", "with --sequence: probability that a detector misses a joint")
      .Option("--frame-drop", 1, "0.02", "with --sequence: probability that a detector misses a whole frame")
      .Option("--layout", 1, "internal", "the detector layout to render: only the points it gives are shown\n"
              "                          (body25-hands, body25, coco18, coco17, coco-wholebody, halpe26,\n"
              "                          mediapipe33, internal = all 57)")
      .Option("--body-only", 0, "", "the same as --layout body25: the hand points of every frame hidden")
      .Option("--floor", 1, "", "with --sequence: score the floor (mocapnet/floor.h) of the last setting with it on or\n"
              "                          off: ankle height, lean, foot contact, sliding, the recovered floor; the clips\n"
              "                          stand on the floor before the camera of --camera-pitch/-roll/-height");
  AddCameraOptions(&args, false);
  AddCameraMountOptions(&args);
  AddModelOptions(&args);
  AddTemporalOptions(&args, FilterMode::kCausal, false);
  AddRefineOptions(&args, false);
  args.Option("--proportions", 1, "off", "with --refine on, also score the refinement through other segment lengths:\n"
              "                          auto (estimated per file and noise level from its frames), true (the ones\n"
              "                          the file was rendered with), or both: auto,true")
      .Option("--render-proportions", 1, "off", "the body the frames are rendered through: off (canonical), a list\n"
              "                          such as thigh=1.1,shin=1.1,upper_arm=0.92 or a JSON file (proportions.h),\n"
              "                          or random:S, each file its own body with every factor uniform in 1 +- S");
  if (int code = ParseOrExit("eval", &args, argv); code >= 0) return code;
  EvaluationOptions o;
  Result<std::vector<double>> noise = args.NumberList("--noise", 0, 200);
  Result<int> stride = args.Integer("--stride", 1, 100000);
  Result<int> seed = args.Integer("--seed", 0, 2147483647);
  Result<int> limit = args.Integer("--limit-frames", 0, 100000000);
  for (const Status& s : {noise.status(), stride.status(), seed.status(), limit.status()}) {
    if (!s.ok()) return Fail("eval", s);
  }
  const std::string format = args.Get("--format");
  if (format != "md" && format != "json") return Fail("eval", Status::InvalidArgument("--format must be md or json"));
  o.noise_pixels = *noise;
  o.stride = *stride;
  o.seed = static_cast<std::uint64_t>(*seed);
  o.limit_frames = *limit;
  o.oracle = args.Has("--oracle");
  if (args.Has("--body-only") && args.Has("--layout") && args.Get("--layout") != "body25") {
    return Fail("eval", Status::InvalidArgument("--body-only is --layout body25: give one of them"));
  }
  const std::string layout_name = args.Has("--body-only") ? "body25" : args.Get("--layout");
  KeypointFormat layout;
  bool hands = false;
  if (!ParseLayout(layout_name, &layout, &hands)) {
    return Fail("eval", Status::InvalidArgument("--layout: expected body25-hands or one of " + KeypointFormatNames() +
                                                ", got '" + layout_name.substr(0, 40) + "'"));
  }
  o.layout = LayoutPoints(layout, hands);
  Result<Camera> camera = ReadCameraOptions(args, o.generator.camera.width, o.generator.camera.height);
  if (!camera.ok()) return Fail("eval", camera.status());
  o.generator.camera = *camera;
  if (!args.Has("--sequence") && (args.Has("--floor") || args.Has("--camera-pitch") || args.Has("--camera-roll") ||
                                   args.Has("--camera-height"))) {
    return Fail("eval", Status::InvalidArgument("--floor and --camera-pitch/-roll/-height need --sequence"));
  }
  if (args.Has("--sequence") && (o.oracle || args.Has("--baseline-split"))) {
    return Fail("eval", Status::InvalidArgument("--sequence scores temporal settings: no --oracle or baselines"));
  }

  Result<std::vector<std::string>> files = Status::InvalidArgument("give --data DIR or --bvh FILES");
  std::string baseline_root, baseline_split;
  if (args.Has("--bvh")) {
    files = MotionFiles(args);
  } else if (args.Has("--data") && args.Has("--split")) {
    files = ReadSplitList(args.Get("--split"), args.Get("--data"), "validation");
    baseline_root = args.Get("--data");
    baseline_split = args.Get("--split");
  } else if (args.Has("--data")) {
    files = CanonicalFilesUnder(args.Get("--data"));
  }
  if (!files.ok()) return Fail("eval", files.status());
  if (args.Has("--baseline-split")) {
    baseline_split = args.Get("--baseline-split");
    baseline_root = args.Get("--baseline-data");
  }
  std::optional<PoseLibrary> baseline;
  if (!args.Has("--no-baselines") && !args.Has("--sequence") && !baseline_split.empty()) {
    Result<std::vector<std::string>> train = ReadSplitList(baseline_split, baseline_root, "train");
    if (!train.ok()) return Fail("eval", train.status());
    LibraryOptions lo;
    lo.stride = 8;
    Result<PoseLibrary> lib = LoadPoseLibrary(*train, lo);
    if (!lib.ok()) return Fail("eval", lib.status());
    baseline = std::move(*lib);
  }
  Result<std::shared_ptr<const PoseModel>> model = LoadModel(args);
  if (!model.ok()) return Fail("eval", model.status());
  const Estimator estimator(*model);
  // With --refine on, refined rows or settings are scored beside the unrefined ones.
  Result<RefineOptions> refine = ParseRefineOptions(args, false);
  if (!refine.ok()) return Fail("eval", refine.status());
  Result<std::shared_ptr<const Refiner>> refiner = LoadRefiner(args, *refine);
  if (!refiner.ok()) return Fail("eval", refiner.status());
  o.refiner = refiner->get();
  const std::string modes = args.Get("--proportions");
  if (modes != "off") {
    if (!o.refiner) return Fail("eval", Status::InvalidArgument("--proportions " + modes + " needs --refine on"));
    for (size_t at = 0; at <= modes.size();) {
      const size_t comma = std::min(modes.find(',', at), modes.size());
      const std::string mode = modes.substr(at, comma - at);
      if (mode == "auto") {
        o.proportions_auto = true;
      } else if (mode == "true") {
        o.proportions_true = true;
      } else {
        return Fail("eval", Status::InvalidArgument("--proportions: expected off, auto, true or auto,true, got '" +
                                                    modes.substr(0, 40) + "'"));
      }
      at = comma + 1;
    }
  }
  const std::string render = args.Get("--render-proportions");
  if (render.rfind("random:", 0) == 0) {
    Result<double> spread = ParseSpread(render.substr(7));
    if (!spread.ok()) return Fail("eval", spread.status().WithContext("--render-proportions"));
    o.render_proportion_spread = *spread;
  } else if (render != "off") {
    Result<ProportionsChoice> body = ParseProportions(render);
    if (!body.ok() || body->estimate) {
      return Fail("eval", body.ok() ? Status::InvalidArgument("--render-proportions: auto is not a body")
                                    : body.status().WithContext("--render-proportions"));
    }
    o.generator.body = body->given;
  }
  if (args.Has("--sequence") && (o.proportions_auto || o.proportions_true || render != "off")) {
    return Fail("eval", Status::InvalidArgument("--proportions and --render-proportions score single frames: no --sequence"));
  }
  if (args.Has("--sequence")) return RunSequence(args, estimator, *files, o, format);
  Result<EvaluationReport> report = RunEvaluation(estimator, *files, baseline ? &*baseline : nullptr, o);
  if (!report.ok()) return Fail("eval", report.status());
  const std::string text = format == "json" ? FormatEvaluationJson(*report) : FormatEvaluationMarkdown(*report);
  std::fputs(text.c_str(), stdout);
  return 0;
}

}  // namespace mocapnet::tools
