// Several people in one sequence: detector frames -> tracks (tracking.h) ->
// one complete motion per person, and the single-person sequence that
// follows the main performer. The one sequence path of `mocapnet convert`,
// the server (one-shot conversions and streaming sessions) and so of the
// client, in steps with explicit inputs (each validates them first):
//
//   MapPeopleJob{frames, camera, threshold, source}.Run()   // a document's people -> PeopleFrames
//   PeopleTracking::Append(people)                          // -> tracks, the main performer, and
//                                                           //    one PersonFrames per output
//   AppendSequencesJob{estimator, frames, people, ...}.Run()  // estimate, refine, filter, append
//
// Both steps after the mapping take any number of frames at a time.
// PeopleTracking is the one tracking algorithm: TrackSequence (the whole
// sequence, `mocapnet convert`) is one Append of every frame, a streaming
// session one Append per request (server/src/tracked_motion.h), and the
// outputs are the same however the frames are split.
//
// AppendSequencesJob continues each person's PersonSequence with its next
// frames, any number at a time: one call with the whole sequence gives the
// same motion as calls with its frames split anywhere, so a session fed
// frame by frame writes what `mocapnet convert` writes. It runs the
// estimator over every person's frames together (shared batches: one
// forward pass per network for all people), while each person keeps its
// own SequenceMotion (hysteresis, filter, hold) and refinement state, so a
// person's motion is the same as if its frames were converted alone. With
// a refiner (refine.h), each person's estimates are refined in order
// (Refiner::RefineSequence) before the filter; with estimate_proportions,
// a person's segment lengths are first estimated from the first frames
// appended for it (Refiner::EstimateProportions on the networks'
// estimates) and it is refined through them from then on.
//
// EstimateSequences is the whole-sequence form: fresh sequences, one job.
//
// Thread safety: the free functions and jobs are pure apart from the
// sequences and estimator they are given (one thread at a time each).
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "mocapnet/estimator.h"
#include "mocapnet/keypoint_io.h"
#include "mocapnet/refine.h"
#include "mocapnet/sequence_motion.h"
#include "mocapnet/tracking.h"

namespace mocapnet {

inline constexpr int kSequenceBatch = 256;

// Every person of every frame of a document, internal format
// (keypoints.h), in the document's order.
struct PeopleFrames {
  std::vector<int> frame_numbers;                // [frame]: as read (file names, CSV frameNumber); may be empty
  std::vector<std::vector<Keypoints2D>> points;  // [frame][detection]
  std::vector<std::vector<int>> detector_ids;    // [frame][detection]: the detector's identity, -1 none
  int frames() const { return static_cast<int>(points.size()); }
};

// A document's people (pixels, as the readers of keypoint_io.h give them)
// to internal frames (ToInternal). Validate() checks the camera (frame size
// and lens) and the threshold ((0, 1]), naming `source`; Run() validates,
// then maps every detection, its errors naming the detection: by `name`
// if set (frame index, person index in the frame), else
// "<source> frame <frame_number> person <k>". A frame of more than
// kMaxPeoplePerFrame people (tracking.h) is refused: "<source> frame
// <frame_number> has 17 people; at most 16 per frame". Nothing is dropped:
// a frame without people stays a frame without people.
struct MapPeopleJob {
  std::span<const KeypointFrame> frames;
  Camera camera;
  float confidence_threshold = keypoints::kDefaultConfidenceThreshold;
  std::string source;
  std::function<std::string(size_t frame, size_t person)> name;

  Status Validate() const;
  Result<PeopleFrames> Run() const;
};

// Input of one SequenceMotion: source[f] indexes points or is -1 (no person).
struct PersonFrames {
  std::vector<Keypoints2D> points;
  std::vector<int> source;
};

// One output's share of the frames of one PeopleTracking::Append. The main
// performer's share (track -1) has every frame: its detection (rule 4 of
// tracking.h), or no person where it is not detected. A track's share has
// the frames from the track's first (or the first its earlier shares did
// not hold) to its last match in these frames, with no person where it was
// not matched (a bridged gap): a gap is only known, and given, once the
// track is matched again, so a track's motion ends at its last match.
struct PersonShare {
  int track = -1;             // -1: the main performer
  PersonFrames frames;
  std::vector<int> frame_of;  // per entry of frames.source: its frame, counted from the first Append
  std::vector<bool> shown;    // per entry: a detection of the track, or any frame of the main share (not a gap)
};

// What one PeopleTracking::Append gives, for its frames.
struct TrackedFrames {
  std::vector<std::vector<int>> track;  // [frame][detection]: track id, -1 not tracked
  std::vector<int> main;                // [frame]: detection of the main performer, or -1
  PersonShare main_share;               // the main performer's frames
  std::vector<PersonShare> shares;      // one per track matched in these frames, in order of first match
};

// Tracks detector frames as they arrive, any number at a time (tracking.h),
// and splits them into each output's frames. Create validates the options;
// Append validates its frames (one detector-id list per frame of points,
// one id per detection; frame numbers are not looked at), then tracks them
// in order; on an error nothing has changed. Copyable: a copy continues
// independently (what a limit check before the work appends to).
class PeopleTracking {
 public:
  static Result<PeopleTracking> Create(const TrackerOptions& options);

  Result<TrackedFrames> Append(const PeopleFrames& frames);

  const Tracker& tracker() const { return tracker_; }
  // The main performer's track at the first frame that showed one (the
  // person `mocapnet convert --people main` starts with), or -1.
  int first_main() const { return first_main_; }

 private:
  explicit PeopleTracking(const TrackerOptions& options) : tracker_(options) {}

  Tracker tracker_;
  std::vector<int> next_frame_;  // by track id: the frame its shares hold next, -1 before its first
  int first_main_ = -1;
};

// A whole sequence tracked: one PeopleTracking::Append of every frame.
struct TrackedSequence {
  std::vector<int> frame_numbers;          // per frame, as read (file names, CSV frameNumber)
  std::vector<std::vector<int>> track;     // [frame][detection]: track id, -1 not tracked
  std::vector<int> main;                   // [frame]: detection of the main performer, or -1
  std::vector<TrackInfo> tracks;           // every track, by id
  std::vector<int> people;                 // the confirmed track ids, by first appearance: person k
  int first_main = -1;                     // PeopleTracking::first_main
  PersonFrames main_frames;                // every frame: the main performer, or no person (--people main)
  std::vector<PersonFrames> track_frames;  // by track id: its first frame to its last match (--people all)
};

// Tracks the frames in order; errors: invalid options, frames of
// mismatched sizes (frame_numbers is empty or one per frame).
Result<TrackedSequence> TrackSequence(PeopleFrames people, const TrackerOptions& options);
// MapPeopleJob{frames, camera, confidence_threshold, where}, then the above.
Result<TrackedSequence> TrackSequence(const std::vector<KeypointFrame>& frames, const Camera& camera,
                                      float confidence_threshold, const TrackerOptions& options,
                                      const std::string& where);

// What runs the networks for AppendSequencesJob: the Estimator on the
// calling thread (LocalSequenceEstimator), the server's batcher, or a
// replay of recorded results. The estimator's results do not depend on how
// frames are batched (estimator.h), so every implementation gives the same
// numbers. A job calls EstimateHeadings once, then Estimate once, each over
// every person's frames of the job concatenated in order.
class SequenceEstimator {
 public:
  virtual ~SequenceEstimator() = default;
  virtual const PoseModel& model() const = 0;
  // out.size() == frames.size(): Estimator::EstimateHeadings.
  virtual void EstimateHeadings(std::span<const Keypoints2D> frames, std::span<Estimator::Heading> out) = 0;
  // out.size() == frames.size(), classes as Estimator::Estimate.
  virtual void Estimate(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out,
                        std::span<const int> classes) = 0;
};

// The Estimator in batches of kSequenceBatch frames on the calling thread.
// `progress`, if set, is called after each Estimate batch with the frames
// estimated so far and the total of that call.
using EstimateProgress = std::function<void(int done, int total)>;
class LocalSequenceEstimator final : public SequenceEstimator {
 public:
  explicit LocalSequenceEstimator(const Estimator& estimator, EstimateProgress progress = {})
      : estimator_(estimator), progress_(std::move(progress)) {}
  const PoseModel& model() const override { return estimator_.model(); }
  void EstimateHeadings(std::span<const Keypoints2D> frames, std::span<Estimator::Heading> out) override;
  void Estimate(std::span<const Keypoints2D> frames, std::span<PoseEstimate> out, std::span<const int> classes) override;

 private:
  const Estimator& estimator_;
  EstimateProgress progress_;
  Estimator::Workspace ws_;
};

// One person's sequence so far: what its next frames continue.
struct PersonSequence {
  // Validates the options and fps (SequenceMotion::Create); the model must outlive it.
  static Result<PersonSequence> Create(const TemporalOptions& options, double fps, const PoseModel& model);

  SequenceMotion motion;
  RefineSequenceState refined;         // the refinement's previous frame
  std::shared_ptr<const Refiner> own;  // the refiner through this person's estimated proportions
  std::optional<ProportionFit> fit;    // set once estimated (estimate_proportions)
};

// Appends frames[k] to people[k] for every k. Inputs, checked by Validate():
// an estimator; as many distinct, non-null sequences as PersonFrames, each
// of whose source entries is -1 (no person) or the next of its points (each
// point once, in order, as PeopleTracking's shares give them);
// estimate_proportions only with a refiner. Outputs, all optional: `stats`
// gets one entry per point, person after person (with a refiner);
// on_estimated gets each person's headings and network estimates before
// refinement (what a later replay of the same frames needs); on_frame gets
// every appended frame as SequenceMotion::Append reports it, person after
// person, `entry` indexing frames[person].source.
struct AppendSequencesJob {
  SequenceEstimator* estimator = nullptr;
  std::span<const PersonFrames> frames;
  std::span<PersonSequence* const> people;
  const Refiner* refiner = nullptr;  // null: no refinement
  Camera camera;                     // the one the points were mapped with (the refinement's)
  bool estimate_proportions = false;

  std::vector<RefineStats>* stats = nullptr;
  std::function<void(size_t person, std::span<const Estimator::Heading> headings,
                     std::span<const PoseEstimate> network)> on_estimated;
  std::function<void(size_t person, size_t entry, const PoseEstimate& frame, bool no_person,
                     const std::array<double, canonical::kChannelCount>* pose)> on_frame;

  Status Validate() const;
  Status Run() const;
};

// One SequenceMotion per person, every frame appended (Finish() gives the
// BVH motion, assembler() the counts): fresh PersonSequences and one
// AppendSequencesJob. `refinement`: `refiner` null for none; `camera` the
// one the points were mapped with; `stats`, if set, gets one entry per
// estimated frame, person after person; with `estimate_proportions`,
// `proportions`, if set, gets one fit per person (the refiner's own
// proportions, not estimated, without).
struct SequenceRefinement {
  const Refiner* refiner = nullptr;
  Camera camera;
  std::vector<RefineStats>* stats = nullptr;
  bool estimate_proportions = false;
  std::vector<ProportionFit>* proportions = nullptr;
};
Result<std::vector<SequenceMotion>> EstimateSequences(const Estimator& estimator, const TemporalOptions& options,
                                                      double fps, std::span<const PersonFrames> people,
                                                      const EstimateProgress& progress = {},
                                                      const SequenceRefinement& refinement = {});

}  // namespace mocapnet
