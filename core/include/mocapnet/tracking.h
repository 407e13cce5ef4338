// Tracking: which person of a frame is which person of the frames before.
//
// Detectors report everyone in view, in no particular order, and most give
// no identities. A Tracker keeps one track per performer and assigns every
// detection of each new frame to a track:
//
//   1. Detector identities first. A detection with a detector_id (OpenPose
//      "person_id", the CSV "skeletonID"; >= 0) joins the live track that
//      carries that id, or starts a new track carrying it. A second
//      detection with the same id in one frame (a detector fault) is treated
//      as having none.
//   2. The other detections are assigned to the live tracks still unmatched
//      in this frame by the Hungarian method (assignment.h), minimising the
//      summed cost. The cost of a (track, detection) pair compares the
//      detection with the track's prediction: the track's last points
//      moved by its velocity (an average of the per-frame displacement of
//      its torso, neck and midhip, between matches that saw both, 0.5
//      weight on the newest; limbs swing faster than the body moves) times
//      the frames since, so people crossing each other keep going the way
//      they went. A point the last detection did not show keeps its earlier
//      place, moved with the body, for up to max_gap_frames, so a partly
//      occluded person is still compared with its whole figure. Over the
//      body points (0-24) visible in both the detection and the prediction
//      (those the track saw at its last match, if there are at least
//      kMinCommonPoints of them, else all), the cost is
//        mean distance of the points, in the track's torso lengths (neck to
//        midhip; a third of its box height while never measured)
//        + |ln(spread of the detection's points / spread of the
//          prediction's)|, spread the mean distance from their centre: a
//          size, and so depth, cue that needs no torso;
//      with fewer common points, the distance of the centres of the visible
//      points' boxes in torso lengths + |ln(torso ratio)| when both torsos
//      are known. A pair costing more than max_cost is never made: that
//      detection starts a new track.
//   3. Start and end. A detection with fewer than min_points visible body
//      points is not tracked (-1; too little to tell who it is). Every other
//      unassigned detection starts a track. A track not matched for more
//      than max_gap_frames consecutive frames ends and is never matched
//      again; a shorter gap (an occlusion, a detector miss) is bridged: the
//      track continues and the frames in between simply have no detection
//      for it. A track observed in fewer than min_track_frames frames is not
//      confirmed: outputs (people lists, person files) leave it out as a
//      spurious detection.
//   4. The main performer, the one a single-person output follows: chosen
//      at the first frame with a tracked person, and again only when its
//      track ends, as the tracked person of that frame with the highest
//        height of its visible body points' bounding box
//        - 0.5 * distance of the box centre from the optical axis
//      (normalized camera units: the largest, most central person); ties:
//      the lower track id. It is then kept by the tracker whatever the
//      detector order. One exception: when the main performer was the only
//      person tracked in the previous frame, and this frame tracks exactly
//      one person on another track, that track becomes the main one. With
//      nobody else in view in either frame this is a single-person video
//      whose person jumped (a cut, a detector glitch), not a second
//      performer.
//
// Track ids are 0, 1, 2, ... in order of first appearance (within a frame,
// in detection order). Keypoints are the internal format (keypoints.h,
// normalized camera coordinates), so the rules do not depend on image size.
//
// Thread safety: one thread at a time per Tracker.
#pragma once

#include <array>
#include <span>
#include <string>
#include <vector>

#include "mocapnet/keypoints.h"
#include "mocapnet/status.h"

namespace mocapnet {

// The most people one frame may show. The tracker's assignment (the
// Hungarian method, assignment.h) grows with the cube of the people in
// view, and the service bounds a request's work, so every program refuses
// more with the same error, naming the file (or request), the frame and
// the count: MapPeopleJob (multi_person.h; `mocapnet convert`, and
// `mocapnet-client` before it sends anything) and the service's request
// reading (400 invalid_keypoints). Refused rather than cut to the most
// confident: no person is dropped silently.
inline constexpr int kMaxPeoplePerFrame = 16;

struct TrackerOptions {
  double max_cost = 1.5;     // torso lengths: pairs costing more are never made
  int max_gap_frames = 30;   // frames a track may go unmatched and still continue (1 s at 30 fps)
  int min_track_frames = 5;  // observed frames for a track to be confirmed
  int min_points = 5;        // visible body points for a detection to be tracked
};

// Field names as the messages, the command line (--track-*) and the
// server's JSON use them: "max_cost" (> 0), "max_gap_frames" (>= 0),
// "min_track_frames" (>= 1), "min_points" (1..25).
Status ValidateTrackerOptions(const TrackerOptions& options);

struct TrackInfo {
  int id = -1;
  int detector_id = -1;  // the detector's identity it carries, or -1
  int first_frame = 0;   // frames counted from 0, the first Update
  int last_frame = 0;    // the last frame it was matched in
  int observed = 0;      // frames it was matched in
  bool ended = false;    // unmatched for more than max_gap_frames
};

class Tracker {
 public:
  static constexpr int kMinCommonPoints = 3;

  // `options` must be valid (ValidateTrackerOptions).
  explicit Tracker(const TrackerOptions& options);

  // Assigns the detections of the next frame: returns per detection its
  // track id, or -1 for a detection too sparse to track. detector_ids is
  // empty (no identities) or holds one entry per detection (-1: none;
  // another size is a caller bug and aborts).
  std::vector<int> Update(std::span<const Keypoints2D> people, std::span<const int> detector_ids = {});

  int frames() const { return frame_; }
  // Every track ever started, indexed by id.
  const std::vector<TrackInfo>& tracks() const { return info_; }
  bool confirmed(int id) const { return info_[id].observed >= options_.min_track_frames; }
  // The main performer's track id, or -1 before the first tracked person.
  int main_track() const { return main_; }
  const TrackerOptions& options() const { return options_; }

 private:
  struct State {
    Keypoints2D last;           // body points: as last observed, or carried along while hidden
    std::array<int, keypoints::kBodyPoints> age{};  // frames since each point was observed
    double velocity[2] = {0, 0};  // per frame, normalized camera units
    bool has_velocity = false;
    double torso = 0;           // last measured torso length, 0 if never measured
  };

  double Cost(const State& track, int frames_since, const Keypoints2D& detection) const;
  int Start(const Keypoints2D& detection, int detector_id);
  void Match(int id, const Keypoints2D& detection);
  void ChooseMain(std::span<const Keypoints2D> people, const std::vector<int>& assigned, int seen_before);

  TrackerOptions options_;
  std::vector<TrackInfo> info_;
  std::vector<State> state_;
  int frame_ = 0;
  int main_ = -1;
};

// The main-performer score of rule 4 (higher is chosen).
double MainPersonScore(const Keypoints2D& person);

}  // namespace mocapnet
