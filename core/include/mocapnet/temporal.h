// Temporal filtering of estimated sequences: orientation hysteresis, the
// One Euro filter, hold and interpolation of missing frames.
//
// The estimator works frame by frame, so on video its output jitters (pixel
// noise becomes angle noise) and a person seen side-on can flip between the
// back (B) and front (C) classes from one frame to the next. A sequence
// (a `mocapnet convert` run, a streaming session) fixes both without
// look-ahead, one SequenceFilter per sequence:
//
//   headings = estimator.EstimateHeadings(frames)    // class A only
//   filter.ChooseClasses(headings, classes)          // hysteresis
//   estimator.Estimate(frames, estimates, ws, classes)
//   filter.Filter(estimates)                         // One Euro, hold
//
// any number of frames at a time, in order; the result does not depend on
// how the frames are split into calls.
//
// Hysteresis. The class in use changes only when class A is confidently on
// another class's side: its heading lies more than hysteresis_degrees outside
// the current class's sector, or outside it by any amount for
// hysteresis_frames consecutive estimable frames. The new class is the one
// whose sector centre is nearest the heading. The first estimable frame
// takes its own class. hysteresis_degrees = 0 and hysteresis_frames = 1 give
// the per-frame choice.
//
// One Euro filter (Casiez, Roussel, Vogel, CHI 2012), per channel: a
// first-order low-pass whose cutoff rises with the filtered speed,
// cutoff = min_cutoff + beta * |speed|, so a still body is smoothed hard
// (low jitter) and a moving one lightly (low lag); the speed itself is
// low-passed at d_cutoff. Rotation channels (degrees) use `angles`, the root
// position (mm) `position`. Rotations are filtered on the circle: each new
// value is unwrapped to within 180 degrees of the previous input, so a
// channel going from +179 to -179 moves by 2 degrees and never through 0;
// outputs are wrapped back to (-180, 180]. Time steps are 1/fps, longer
// across missing frames.
//
// Missing frames (result != kOk): Filter holds the last output (result
// kFilled); before the first estimate there is nothing to hold and the frame
// is left as it is (kTooFewPoints, fallback channels; MotionAssembler shows
// such frames as the first estimate). SmoothOffline interpolates missing
// frames between two estimates (angles along the shorter arc), holds the
// nearest estimate at the ends, then smooths without lag: the mean of the
// One Euro filter run forwards and run backwards in time, which is
// time-symmetric (a symmetric bump stays centred; for a linear filter it is
// zero-phase with the magnitude response of filtering twice).
//
// Thread safety: TemporalOptions and the free functions are plain values and
// pure functions; a SequenceFilter is used by one thread at a time.
#pragma once

#include <array>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mocapnet/estimator.h"
#include "mocapnet/pose_model.h"
#include "mocapnet/status.h"

namespace mocapnet {

// Frame rates, frames per second: the range a command line or a request
// accepts (a filter takes any rate > 0 up to kMaxFps), and the default.
inline constexpr double kMinFps = 0.1, kMaxFps = 10000, kDefaultFps = 30;

enum class FilterMode {
  kOff,      // per-frame output, missing frames held
  kCausal,   // One Euro, no look-ahead (live)
  kOffline,  // SmoothOffline over the whole sequence
};

struct OneEuroParameters {
  double min_cutoff;  // Hz, cutoff when still
  double beta;        // Hz per unit/s of speed
  double d_cutoff;    // Hz, cutoff of the speed estimate
};

// Defaults chosen on the validation split; see models/README.md, "Sequences".
struct TemporalOptions {
  FilterMode filter = FilterMode::kCausal;
  OneEuroParameters angles{1.0, 0.02, 1.0};     // degrees
  OneEuroParameters position{0.5, 0.002, 1.0};  // mm
  double hysteresis_degrees = 15;
  int hysteresis_frames = 6;
};

// Field names, as used by SetTemporalOption, the messages and the server's
// JSON: "filter" (off | causal | offline), "filter.min_cutoff",
// "filter.beta", "filter.d_cutoff" (angles), "filter.position_min_cutoff",
// "filter.position_beta", "filter.position_d_cutoff",
// "hysteresis.degrees", "hysteresis.frames".
//
// Checks every field's range; the message names the first bad field, e.g.
// "filter.min_cutoff must be > 0, got -1".
Status ValidateTemporalOptions(const TemporalOptions& options);
// Sets one field from its text ("causal", "0.5"); refuses an unknown field,
// a malformed number or a value out of range, leaving `options` unchanged.
Status SetTemporalOption(std::string_view field, std::string_view value, TemporalOptions* options);
// Every field name, in the order above.
const std::vector<std::string_view>& TemporalOptionFields();
// One field's current value as SetTemporalOption accepts it.
std::string TemporalOptionValue(const TemporalOptions& options, std::string_view field);
// One line recording every setting, for summaries and session metadata:
// "filter=causal filter.min_cutoff=1 ... hysteresis.frames=8".
std::string DescribeTemporalOptions(const TemporalOptions& options);

const char* FilterModeName(FilterMode mode);

// The One Euro filter of one scalar signal.
class OneEuroFilter {
 public:
  explicit OneEuroFilter(const OneEuroParameters& parameters) : p_(parameters) {}
  // The filtered value of sample x, dt seconds after the previous sample
  // (ignored for the first).
  double Next(double x, double dt);
  void Reset() { started_ = false; }

 private:
  OneEuroParameters p_;
  bool started_ = false;
  double x_ = 0, y_ = 0, dx_ = 0;
};

// The One Euro filter of an angle in degrees, on the circle (see above).
class AngleFilter {
 public:
  explicit AngleFilter(const OneEuroParameters& parameters) : filter_(parameters) {}
  double Next(double degrees, double dt);  // in (-180, 180]
  void Reset();

 private:
  OneEuroFilter filter_;
  bool started_ = false;
  double unwrapped_ = 0;  // the previous input, unwrapped
};

// The One Euro filter of whole canonical motion rows: OneEuroFilter on the
// root position channels, AngleFilter on the rotation channels.
class RowFilter {
 public:
  explicit RowFilter(const TemporalOptions& options);
  // Filters `channels` (canonical::kChannelCount values) in place.
  void Next(double* channels, double dt);

 private:
  std::vector<OneEuroFilter> positions_;
  std::vector<AngleFilter> angles_;
  std::vector<int> slot_;  // per channel: index into positions_ (>= 0), or -1 - index into angles_
};

class SequenceFilter {
 public:
  // Validates options and fps (> 0). The model (its heading sectors) must
  // outlive the filter.
  static Result<SequenceFilter> Create(const TemporalOptions& options, double fps, const PoseModel& model);

  // The class each of the next headings.size() frames must use, into
  // classes (same size): -1 for a frame that is not estimable, which does
  // not change the state.
  void ChooseClasses(std::span<const Estimator::Heading> headings, std::span<int> classes);
  // Filters the next estimates.size() frames in place (see above): the One
  // Euro filter when options().filter is kCausal; with kOff and kOffline
  // only the hold of missing frames (the offline pass is SmoothOffline).
  void Filter(std::span<PoseEstimate> estimates);

  const TemporalOptions& options() const { return options_; }
  double fps() const { return fps_; }

 private:
  SequenceFilter(const TemporalOptions& options, double fps, const PoseModel& model);

  TemporalOptions options_;
  double fps_;
  const PoseModel* model_;
  // Hysteresis state.
  int current_ = -1;
  int outside_run_ = 0;
  // Filter state.
  RowFilter rows_;
  bool have_output_ = false;
  std::array<double, canonical::kChannelCount> last_output_{};
  int frames_since_output_ = 0;
};

// The offline pass over a whole sequence (see above), in place. Does
// nothing when no frame is estimated. `options` must be valid and fps > 0.
void SmoothOffline(const TemporalOptions& options, double fps, std::span<PoseEstimate> estimates);

}  // namespace mocapnet
