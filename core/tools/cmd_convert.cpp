// mocapnet convert: 2D keypoint files -> a complete BVH file.
#include <unistd.h>

#include <chrono>
#include <cstdio>

#include "commands.h"
#include "model_options.h"
#include "mocapnet/estimator.h"
#include "mocapnet/keypoint_io.h"
#include "mocapnet/refine.h"
#include "mocapnet/sequence_motion.h"
#include "mocapnet/temporal.h"
#include "refine_options.h"
#include "temporal_options.h"

namespace mocapnet::tools {

namespace {

constexpr int kBatch = 256;
// The whole sequence is known, so the zero-lag pass is the default (see
// models/README.md, "Sequences").
constexpr FilterMode kDefaultFilter = FilterMode::kOffline;
// Refinement is on: more accurate and less jittery at every noise level
// measured, at about 1 ms per frame (README.md, "Refinement").
constexpr bool kDefaultRefine = true;

void ShowProgress(int done, int total) {
  const int width = 40, filled = total ? width * done / total : width;
  std::fprintf(stderr, "\r[%-*.*s] %d/%d frames", width, filled, "########################################", done, total);
  if (done == total) std::fputc('\n', stderr);
  std::fflush(stderr);
}

// "refine=on ...: N of M frames refined, reprojection A -> B px" for the summary.
std::string DescribeRefinement(const RefineOptions& options, const std::vector<RefineStats>& stats) {
  std::string out = DescribeRefineOptions(options);
  if (!options.enabled) return out;
  int refined = 0, fitted = 0;
  double before = 0, after = 0;
  for (const RefineStats& s : stats) {
    refined += s.refined;
    if (s.points == 0) continue;
    ++fitted;
    before += s.initial_pixels;
    after += s.final_pixels;
  }
  char text[160];
  std::snprintf(text, sizeof text, ": %d of %zu frames refined, mean reprojection %.1f -> %.1f px", refined,
                stats.size(), fitted ? before / fitted : 0.0, fitted ? after / fitted : 0.0);
  return out + text;
}

}  // namespace

int RunConvert(const std::vector<std::string>& argv) {
  Args args("mocapnet convert --from PATH --size W H -o OUT.bvh [options]",
            "Estimates 3D motion from 2D keypoints and writes a complete BVH file on the canonical\n"
            "armature: a T-pose first frame, then one frame per input frame. The class (back or front) switches\n"
            "only past a hysteresis margin, and the motion is smoothed over time (mocapnet/temporal.h). Frames\n"
            "without a person or with too few visible joints are interpolated between their neighbours with\n"
            "--filter offline, else repeat the previous pose; the summary counts them and records the settings.");
  args.Option("--from", 1, "", "OpenPose JSON file, folder of OpenPose JSON files, or MocapNET CSV")
      .Option("--size", 2, "", "frame width and height in pixels of the video the keypoints come from")
      .Option("--fps", 1, "30", "frame rate of the output BVH")
      .Option("--threshold", 1, "0.1", "keypoint confidence below which a point counts as not visible")
      .Option("-o", 1, "", "output BVH file")
      .Option("--quiet", 0, "", "no progress bar and no summary");
  AddModelOptions(&args);
  AddTemporalOptions(&args, kDefaultFilter);
  AddRefineOptions(&args, kDefaultRefine);
  if (int code = ParseOrExit("convert", &args, argv); code >= 0) return code;
  if (!args.Has("--from") || !args.Has("--size") || !args.Has("-o")) {
    return Fail("convert", Status::InvalidArgument("--from, --size and -o are required"));
  }
  Result<int> width = args.Integer("--size", 1, 65536, 0), height = args.Integer("--size", 1, 65536, 1);
  Result<double> fps = args.Number("--fps", 0.1, 10000);
  Result<double> threshold = args.Number("--threshold", 1e-6, 1.0);
  Result<TemporalOptions> temporal = ParseTemporalOptions(args, kDefaultFilter);
  Result<RefineOptions> refine = ParseRefineOptions(args, kDefaultRefine);
  for (const Status& s : {width.status(), height.status(), fps.status(), threshold.status(), temporal.status(),
                          refine.status()}) {
    if (!s.ok()) return Fail("convert", s);
  }
  const auto start = std::chrono::steady_clock::now();
  const std::string from = args.Get("--from");
  Result<std::vector<KeypointFrame>> frames = ReadKeypoints(from, *width, *height);
  if (!frames.ok()) return Fail("convert", frames.status());
  if (frames->empty()) return Fail("convert", Status::InvalidArgument(from + ": no frames"));

  // Map every frame first, so a bad frame fails before any work is done.
  const Camera camera = Camera::ForFrame(*width, *height);
  std::vector<Keypoints2D> points;
  std::vector<int> source;  // index into points, or -1 for no person
  for (const KeypointFrame& f : *frames) {
    const int main = SelectMainPerson(f);
    if (main < 0) {
      source.push_back(-1);
      continue;
    }
    Result<Keypoints2D> k = ToInternal(f.people[main], camera, static_cast<float>(*threshold),
                                       from + " frame " + std::to_string(f.frame_number) + " person " + std::to_string(main));
    if (!k.ok()) return Fail("convert", k.status());
    source.push_back(static_cast<int>(points.size()));
    points.push_back(*k);
  }

  Result<std::shared_ptr<const PoseModel>> model = LoadModel(args);
  if (!model.ok()) return Fail("convert", model.status());
  Result<std::shared_ptr<const Refiner>> refiner = LoadRefiner(args, *refine);
  if (!refiner.ok()) return Fail("convert", refiner.status());
  const bool progress = !args.Has("--quiet") && isatty(STDERR_FILENO);
  const Estimator estimator(*model);
  Result<SequenceMotion> motion = SequenceMotion::Create(*temporal, *fps, **model);
  if (!motion.ok()) return Fail("convert", motion.status());
  Estimator::Workspace ws;
  const auto estimate_start = std::chrono::steady_clock::now();
  std::vector<Estimator::Heading> headings(points.size());
  for (size_t first = 0; first < points.size(); first += kBatch) {
    const size_t n = std::min<size_t>(kBatch, points.size() - first);
    estimator.EstimateHeadings({points.data() + first, n}, {headings.data() + first, n}, &ws);
  }
  std::vector<int> classes(points.size());
  motion->ChooseClasses(headings, classes);
  std::vector<PoseEstimate> estimates(points.size());
  for (size_t first = 0; first < points.size(); first += kBatch) {
    const size_t n = std::min<size_t>(kBatch, points.size() - first);
    estimator.Estimate({points.data() + first, n}, {estimates.data() + first, n}, &ws, {classes.data() + first, n});
    if (progress) ShowProgress(static_cast<int>(first + n), static_cast<int>(points.size()));
  }
  const double estimate_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - estimate_start).count();
  // Refined in order (each frame pulled toward the previous), then filtered (refine.h).
  std::vector<RefineStats> refined(points.size());
  if (*refiner) {
    RefineSequenceState state;
    (*refiner)->RefineSequence(points, camera, estimates, &state, refined);
  }
  motion->Append(estimates, source);
  const MotionAssembler& assembler = motion->assembler();
  const std::string out = args.Get("-o");
  if (Status s = WriteBvhFile(out, motion->Finish()); !s.ok()) return Fail("convert", s);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!args.Has("--quiet")) {
    std::printf("%s: %d frames (+ T-pose), %d estimated, %d without a person, %d with too few joints; "
                "lambda %.1f, %.2f s in all, estimator %.0f frames/s; temporal: %s; %s\n",
                out.c_str(), assembler.frames(), assembler.estimated(), assembler.no_person(),
                assembler.too_few_points(), (*model)->lambda(), seconds,
                points.empty() ? 0.0 : points.size() / std::max(1e-9, estimate_seconds),
                DescribeTemporalOptions(*temporal).c_str(), DescribeRefinement(*refine, refined).c_str());
  }
  return 0;
}

}  // namespace mocapnet::tools
