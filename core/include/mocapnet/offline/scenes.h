// Scenes of several performers for testing and measuring tracking
// (mocapnet/tracking.h): CMU motion rendered as one camera would see two or
// three people, and the scores behind `mocapnet track-eval`.
//
// Rendering. Performer p plays clip clips[p] of the library from its first
// pose (forwards then backwards when the clip is shorter than the scene, so
// the motion never jumps), its root turned by a per-performer heading
// (seeded), and its horizontal root position replaced by the layout's path
// (the clip's own vertical root motion is kept); the hips start 20 cm above
// the camera's centre line at the path's depth. A frame in which a
// performer leaves the image reports nobody for it (in the scene and alone). Layouts:
//   kApart     side by side at 4.5 m, evenly spread over the middle 60 % of
//              the image, each swaying +-10 cm sideways: they never meet;
//   kCrossing  performer 0 walks from 20 % to 80 % of the image width at
//              4.5 m, performer 1 the other way at 6 m, so they pass in
//              front of each other mid-scene; performer 2 (if any) sways at
//              the centre 7.5 m away and both pass in front of it.
// Each render has the training generator's self-occlusion (and Gaussian
// pixel noise of noise_pixels per 1920 px, if set); then, when occlusion is
// on, a point is hidden by a nearer performer when it falls inside that
// performer's silhouette: discs around its bones (torso 200 mm, head
// 120 mm, limbs 70 mm radius, at its depth). A detection left with fewer
// than 5 visible body points is not reported (the detector missed it). The
// detections of a frame are in shuffled order (seeded) when shuffle is on,
// and carry detector_id 100 + p when detector_ids is on.
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <vector>

#include "mocapnet/estimator.h"
#include "mocapnet/keypoint_io.h"
#include "mocapnet/offline/dataset.h"
#include "mocapnet/temporal.h"
#include "mocapnet/tracking.h"

namespace mocapnet {

enum class SceneLayout { kApart, kCrossing };
const char* SceneLayoutName(SceneLayout layout);  // "apart", "crossing"

struct SceneOptions {
  SceneLayout layout = SceneLayout::kApart;
  int frames = 200;
  bool shuffle = true;
  bool detector_ids = false;
  bool occlusion = true;
  double noise_pixels = 0;
  std::uint64_t seed = 1;
  Camera camera = Camera::ForFrame(1920, 1080);
};

inline constexpr int kMaxScenePeople = 3;

struct Scene {
  Camera camera;                                  // the frames' camera
  std::vector<KeypointFrame> frames;              // what the detector reports, pixels
  std::vector<std::vector<int>> performer;        // [frame][detection]: who it is
  std::vector<std::vector<KeypointFrame>> unoccluded;  // [performer]: its renders with nobody else in view
  std::vector<MotionMatrix> truth;                // [performer]: the rendered canonical rows, one per frame
};

// clips: one library clip index per performer (1 to kMaxScenePeople).
Result<Scene> RenderScene(const PoseLibrary& library, const std::vector<int>& clips, const SceneOptions& options);

// How a scene converts, per performer and in all.
//   identity switches  consecutive detections of the performer (skipping
//                      frames it is not detected or not tracked) that fall
//                      in different tracks;
//   MPJPE-PA           over the frames the performer is detected, against
//                      its truth: of the motion of its track (the confirmed
//                      track holding most of its detections; --people all);
//                      "alone", of converting its own detections of the
//                      scene with nobody else's (--people main), which is
//                      what tracking must not make worse; and
//                      "unoccluded", of converting its renders without the
//                      others in front (what their occlusion costs). Frames
//                      its track does not cover count in `uncovered`, not
//                      scored;
//   main switches      frames whose main-performer output (--people main)
//                      shows a different performer than the previous frame
//                      that showed one; "per-frame choice switches" the same
//                      for SelectMainPerson frame by frame (the single-person
//                      output before tracking);
//   frames/s           person-frames per second of tracking and estimating
//                      the scene, and of converting each performer alone.
struct PerformerScores {
  int detected = 0;   // frames it was reported in
  int switches = 0;
  int uncovered = 0;
  double mpjpe_pa = 0, alone_mpjpe_pa = 0, unoccluded_mpjpe_pa = 0;  // mm
};
struct SceneScores {
  std::string name;  // e.g. "2 crossing, no ids"
  std::vector<PerformerScores> performers;
  int main_switches = 0;
  int per_frame_switches = 0;  // SelectMainPerson (keypoint_io.h) frame by frame
  int main_frames = 0;  // frames the main output shows a performer
  double person_frames_per_second = 0, alone_frames_per_second = 0;
};

Result<SceneScores> EvaluateScene(const Estimator& estimator, const Scene& scene, const TemporalOptions& temporal,
                                  const TrackerOptions& tracker, double fps);

std::string FormatSceneMarkdown(const std::vector<SceneScores>& scores);

}  // namespace mocapnet
