// mocapnet convert: 2D keypoint files -> a complete BVH file.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "input_options.h"
#include "model_options.h"
#include "mocapnet/estimator.h"
#include "mocapnet/floor.h"
#include "mocapnet/keypoint_io.h"
#include "mocapnet/multi_person.h"
#include "mocapnet/offline/reprojection.h"
#include "mocapnet/refine.h"
#include "mocapnet/sequence_motion.h"
#include "mocapnet/temporal.h"
#include "refine_options.h"
#include "temporal_options.h"

namespace mocapnet::tools {

namespace {

// The whole sequence is known, so the zero-lag pass is the default (see
// models/README.md, "Sequences").
constexpr FilterMode kDefaultFilter = FilterMode::kOffline;
// Refinement is on: more accurate and less jittery at every noise level
// measured, at about 1 ms per frame (README.md, "Refinement").
constexpr bool kDefaultRefine = true;
// The refinement fits through the performer's segment lengths, estimated
// from the sequence: 7-13 % lower MPJPE-PA for bodies unlike the armature,
// no change for the armature's own (models/README.md, "Proportions").
constexpr const char* kDefaultProportions = "auto";

// The floor is on: upright motion standing on Y = 0 with planted feet
// (README.md, "Floor"; models/README.md, "Floor and foot contact").
constexpr bool kDefaultFloor = true;

Result<bool> ParseOnOff(const Args& args, const std::string& option) {
  const std::string v = args.Get(option);
  if (v == "on") return true;
  if (v == "off") return false;
  return Status::InvalidArgument(option + " must be on or off, got '" + v.substr(0, 40) + "'");
}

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

// "proportions=auto: person 0 spine=1.020,... (48 frames, 12.1 -> 7.3 px)" for the summary.
std::string DescribeProportions(const ProportionsChoice& choice, const std::vector<ProportionFit>& fits) {
  std::string out = "proportions=" + choice.Describe();
  if (!choice.estimate) return out;
  for (size_t k = 0; k < fits.size(); ++k) {
    char text[96];
    std::snprintf(text, sizeof text, " (%s%d frames, fit %.1f -> %.1f px)", fits[k].estimated ? "" : "not estimated, ",
                  fits[k].frames, fits[k].initial_pixels, fits[k].final_pixels);
    out += (k ? "; person " : ": person ") + std::to_string(k) + " " + FormatBodyProportions(fits[k].proportions) + text;
  }
  return out;
}

std::string PersonFile(int person) { return "person-" + std::to_string(person) + ".bvh"; }

// --people all: DIR/person-<k>.bvh per confirmed track, then DIR/tracks.json.
Status WritePeople(const std::string& dir, const TrackedSequence& tracked, const std::vector<Motion>& motions) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::IoError(dir + ": cannot create directory (" + ec.message() + ")");
  const int main_track = tracked.first_main;  // the person the default output (--people main) starts with
  nlohmann::json people = nlohmann::json::array();
  int main_person = -1;
  for (size_t k = 0; k < motions.size(); ++k) {
    MOCAPNET_RETURN_IF_ERROR(WriteBvhFile(dir + "/" + PersonFile(static_cast<int>(k)), motions[k]));
    const TrackInfo& info = tracked.tracks[tracked.people[k]];
    people.push_back({{"person", k}, {"file", PersonFile(static_cast<int>(k))}, {"track", info.id},
                      {"detector_id", info.detector_id}, {"first_frame", info.first_frame},
                      {"last_frame", info.last_frame}, {"first_frame_number", tracked.frame_numbers[info.first_frame]},
                      {"last_frame_number", tracked.frame_numbers[info.last_frame]}, {"observed_frames", info.observed}});
    if (info.id == main_track) main_person = static_cast<int>(k);
  }
  const nlohmann::json doc = {{"frames", tracked.main.size()},
                              {"main_person", main_person < 0 ? nlohmann::json() : nlohmann::json(main_person)},
                              {"unconfirmed_tracks", tracked.tracks.size() - tracked.people.size()},
                              {"people", people}};
  return WriteFileAtomically(dir + "/tracks.json", doc.dump(2) + "\n");
}

// --reprojection: how far the main person's motion, in the camera's frame
// (before the floor), projects from its keypoints; each input frame with a
// person is row f + 1 of the motion (row 0 is the T-pose).
Reprojection MeasureMotion(const SequenceMotion& sequence, const PersonFrames& person, const Camera& camera,
                           int* frames) {
  SequenceMotion camera_frame = sequence;
  camera_frame.SetFloor(false);
  const Motion motion = camera_frame.Finish();
  ReprojectionMean mean;
  for (size_t f = 0; f < person.source.size() && static_cast<int>(f) + 1 < motion.frame_count(); ++f) {
    Reprojection r;
    if (person.source[f] >= 0 && MeasureReprojection(motion.frames.row(f + 1).data(), person.points[person.source[f]], camera, &r)) {
      mean.Add(r);
    }
  }
  *frames = mean.frames();
  return mean.Mean();
}

// The table --reprojection writes: per group, then per point, percent of the torso length.
std::string FormatReprojection(const Reprojection& r, int frames, size_t total) {
  std::string out = "# mocapnet convert --reprojection: mean distance of the projected skeleton from the keypoints,\n"
                    "# percent of the keypoints' torso length (neck to midhip); raw, and after the best 2D similarity\n"
                    "# frames measured: " + std::to_string(frames) + " of " + std::to_string(total) + "\n"
                    "group raw_percent fitted_percent frames\n";
  for (int g = 0; g < kReprojectionGroups; ++g) {
    char line[96];
    std::snprintf(line, sizeof line, "%s %.2f %.2f %d\n", std::string(ReprojectionGroupName(g)).c_str(),
                  100 * r.raw[g], 100 * r.fitted[g], r.count[g]);
    out += line;
  }
  out += "# per point: raw_percent fitted_percent and the mean offset of the projection from the keypoint\n"
         "# (dx right, dy down), percent of the torso length\n"
         "point name raw_percent fitted_percent dx_percent dy_percent frames\n";
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    if (r.point_count[p] == 0) continue;
    char line[160];
    std::snprintf(line, sizeof line, "point %s %.2f %.2f %.2f %.2f %d\n", std::string(keypoints::PointName(p)).c_str(),
                  100 * r.point_raw[p], 100 * r.point_fitted[p], 100 * r.point_dx[p], 100 * r.point_dy[p],
                  r.point_count[p]);
    out += line;
  }
  return out;
}

}  // namespace

int RunConvert(const std::vector<std::string>& argv) {
  Args args("mocapnet convert --from PATH --size W H -o OUT.bvh [options]",
            "Estimates 3D motion from 2D keypoints and writes a complete BVH file on the canonical\n"
            "armature: a T-pose first frame, then one frame per input frame. The class (back or front) switches\n"
            "only past a hysteresis margin, and the motion is smoothed over time (mocapnet/temporal.h). Frames\n"
            "without a person or with too few visible joints are interpolated between their neighbours with\n"
            "--filter offline, else repeat the previous pose; the summary counts them and records the settings.\n"
            "People are tracked across frames (mocapnet/tracking.h): the output follows the main performer, or\n"
            "with --people all every tracked person gets its own BVH.");
  args.Option("--from", 1, "", "OpenPose JSON file or folder, MMPose predictions JSON, or MocapNET CSV")
      .Option("--size", 2, "", "frame width and height in pixels of the video the keypoints come from")
      .Option("--fps", 1, NumberText(kDefaultFps), "frame rate of the output BVH")
      .Option("--threshold", 1, NumberText(keypoints::kDefaultConfidenceThreshold),
              "keypoint confidence below which a point counts as not visible")
      .Option("-o", 1, "", "output BVH file, or with --people all the output directory")
      .Option("--people", 1, "main", "main: one BVH of the main performer (the largest, most central person at\n"
              "                          the start, kept by the tracker); all: DIR/person-<k>.bvh per tracked\n"
              "                          person (k by first appearance) and DIR/tracks.json (mocapnet/tracking.h)")
      .Option("--floor", 1, kDefaultFloor ? "on" : "off",
              "on: learn the camera's pitch, roll and height from the motion, write it upright with the floor\n"
              "                          at Y = 0 and planted feet locked (mocapnet/floor.h); off: the camera's frame")
      .Option("--reprojection", 1, "", "also write to this file how far the main person's motion (camera frame, before\n"
              "                          the floor) projects from its keypoints, per joint group, in percent of the torso\n"
              "                          length: raw and after a 2D similarity fit (mocapnet/offline/reprojection.h)")
      .Option("--quiet", 0, "", "no progress bar and no summary");
  AddCoordinatesOption(&args);
  AddCameraOptions(&args, true);
  AddModelOptions(&args);
  AddTemporalOptions(&args, kDefaultFilter);
  AddRefineOptions(&args, kDefaultRefine);
  AddProportionsOption(&args, kDefaultProportions);
  if (int code = ParseOrExit("convert", &args, argv); code >= 0) return code;
  if (!args.Has("--from") || !args.Has("--size") || !args.Has("-o")) {
    return Fail("convert", Status::InvalidArgument("--from, --size and -o are required"));
  }
  Result<int> width = args.Integer("--size", 1, kMaxFrameSide, 0), height = args.Integer("--size", 1, kMaxFrameSide, 1);
  Result<double> fps = args.Number("--fps", kMinFps, kMaxFps);
  Result<double> threshold = args.Number("--threshold", keypoints::kMinConfidenceThreshold, 1.0);
  Result<TemporalOptions> temporal = ParseTemporalOptions(args, kDefaultFilter);
  Result<RefineOptions> refine = ParseRefineOptions(args, kDefaultRefine);
  if (!refine.ok()) return Fail("convert", refine.status());
  Result<ProportionsChoice> proportions = ParseProportionsOption(args, *refine);
  if (!proportions.ok()) return Fail("convert", proportions.status());
  Result<bool> floor = ParseOnOff(args, "--floor");
  const std::string people_mode = args.Get("--people");
  if (people_mode != "main" && people_mode != "all") {
    return Fail("convert", Status::InvalidArgument("--people must be main or all, got '" + people_mode + "'"));
  }
  const bool all = people_mode == "all";
  if (all && args.Has("--reprojection")) {
    return Fail("convert", Status::InvalidArgument("--reprojection measures the main person: it needs --people main"));
  }
  Result<Coordinates> coordinates = ReadCoordinatesOption(args);
  for (const Status& s : {width.status(), height.status(), fps.status(), threshold.status(), temporal.status(),
                          refine.status(), floor.status(), coordinates.status()}) {
    if (!s.ok()) return Fail("convert", s);
  }
  Result<Camera> camera = ReadCameraOptions(args, *width, *height);
  if (!camera.ok()) return Fail("convert", camera.status());
  const auto start = std::chrono::steady_clock::now();
  const std::string from = args.Get("--from");
  Result<KeypointInput> input = ReadKeypoints(from, {*width, *height, *coordinates});
  if (!input.ok()) return Fail("convert", input.status());
  if (input->frames.empty()) return Fail("convert", Status::InvalidArgument(from + ": no frames"));

  // Map and track every frame first, so a bad frame fails before any work is done.
  Result<TrackedSequence> tracked =
      TrackSequence(input->frames, *camera, static_cast<float>(*threshold), TrackerOptions{}, from);
  if (!tracked.ok()) return Fail("convert", tracked.status());
  std::vector<PersonFrames> people;
  if (all) {
    for (int id : tracked->people) people.push_back(std::move(tracked->track_frames[id]));
  } else {
    people.push_back(std::move(tracked->main_frames));
  }

  Result<std::shared_ptr<const PoseModel>> model = LoadModel(args);
  if (!model.ok()) return Fail("convert", model.status());
  Result<std::shared_ptr<const Refiner>> refiner = LoadRefiner(args, *refine, proportions->given);
  if (!refiner.ok()) return Fail("convert", refiner.status());
  const bool progress = !args.Has("--quiet") && isatty(STDERR_FILENO);
  const Estimator estimator(*model);
  const auto estimate_start = std::chrono::steady_clock::now();
  // Each person's estimates refined in order (each frame pulled toward the previous), then filtered (refine.h).
  std::vector<RefineStats> refined;
  std::vector<ProportionFit> fits;
  Result<std::vector<SequenceMotion>> motions =
      EstimateSequences(estimator, *temporal, *fps, people, progress ? ShowProgress : EstimateProgress(),
                        {refiner->get(), *camera, &refined, proportions->estimate, &fits});
  if (!motions.ok()) return Fail("convert", motions.status());
  const double estimate_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - estimate_start).count();
  size_t estimated_points = 0;
  for (const PersonFrames& p : people) estimated_points += p.points.size();
  std::vector<Motion> finished;
  std::vector<FloorEstimate> floors(motions->size());
  for (size_t k = 0; k < motions->size(); ++k) {
    (*motions)[k].SetFloor(*floor);
    finished.push_back((*motions)[k].Finish(&floors[k]));
  }
  const std::string out = args.Get("-o");
  if (Status s = all ? WritePeople(out, *tracked, finished) : WriteBvhFile(out, finished.front()); !s.ok()) {
    return Fail("convert", s);
  }
  std::string reprojection_summary;
  if (args.Has("--reprojection")) {
    int measured = 0;
    const Reprojection r = MeasureMotion(motions->front(), people.front(), *camera, &measured);
    if (Status s = WriteFileAtomically(args.Get("--reprojection"), FormatReprojection(r, measured, people.front().source.size()));
        !s.ok()) {
      return Fail("convert", s);
    }
    char text[128];
    std::snprintf(text, sizeof text, "; reprojection %.1f %% of the torso raw, %.1f %% after a 2D fit (%d frames)",
                  100 * r.raw[kReprojectAll], 100 * r.fitted[kReprojectAll], measured);
    reprojection_summary = text;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!args.Has("--quiet")) {
    for (size_t k = 0; k < motions->size(); ++k) {
      const MotionAssembler& assembler = (*motions)[k].assembler();
      std::printf("%s: %d frames (+ T-pose), %d estimated, %d without a person, %d with too few joints; %s\n",
                  all ? (out + "/" + PersonFile(static_cast<int>(k))).c_str() : out.c_str(), assembler.frames(),
                  assembler.estimated(), assembler.no_person(), assembler.too_few_points(),
                  *floor ? DescribeFloor(floors[k]).c_str() : "floor: off (camera frame)");
    }
    std::printf("%s: %zu %s; coordinates %s%s, camera %s; lambda %.1f, %.2f s in all, estimator %.0f frames/s; "
                "temporal: %s; %s; %s%s\n",
                out.c_str(), motions->size(), motions->size() == 1 ? "person" : "people",
                std::string(CoordinatesName(input->coordinates)).c_str(),
                *coordinates == Coordinates::kAuto ? " (auto)" : "", DescribeCamera(*camera).c_str(),
                (*model)->lambda(), seconds, estimated_points / std::max(1e-9, estimate_seconds),
                DescribeTemporalOptions(*temporal).c_str(), DescribeRefinement(*refine, refined).c_str(),
                DescribeProportions(*proportions, fits).c_str(), reprojection_summary.c_str());
  }
  return 0;
}

}  // namespace mocapnet::tools
