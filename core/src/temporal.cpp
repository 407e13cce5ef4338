#include "mocapnet/temporal.h"

#include <charconv>
#include <cmath>
#include <cstdio>

#include "mocapnet/armature.h"

namespace mocapnet {

namespace {

// (-180, 180].
double Wrap(double degrees) {
  const double r = std::remainder(degrees, 360.0);
  return r == -180.0 ? 180.0 : r;
}

// One numeric field of TemporalOptions: its name, how to read and write it,
// and its range (lo exclusive when lo_open).
struct Field {
  std::string_view name;
  double (*get)(const TemporalOptions&);
  void (*set)(TemporalOptions*, double);
  double lo;
  bool lo_open;
  double hi;
  bool integer;
};

#define MOCAPNET_FIELD(name, member, lo, lo_open, hi, integer)                               \
  Field {                                                                                     \
    name, [](const TemporalOptions& o) { return static_cast<double>(o.member); },            \
        [](TemporalOptions* o, double v) { o->member = static_cast<decltype(o->member)>(v); }, \
        lo, lo_open, hi, integer                                                              \
  }

const Field kFields[] = {
    MOCAPNET_FIELD("filter.min_cutoff", angles.min_cutoff, 0, true, 1000, false),
    MOCAPNET_FIELD("filter.beta", angles.beta, 0, false, 1000, false),
    MOCAPNET_FIELD("filter.d_cutoff", angles.d_cutoff, 0, true, 1000, false),
    MOCAPNET_FIELD("filter.position_min_cutoff", position.min_cutoff, 0, true, 1000, false),
    MOCAPNET_FIELD("filter.position_beta", position.beta, 0, false, 1000, false),
    MOCAPNET_FIELD("filter.position_d_cutoff", position.d_cutoff, 0, true, 1000, false),
    MOCAPNET_FIELD("hysteresis.degrees", hysteresis_degrees, 0, false, 180, false),
    MOCAPNET_FIELD("hysteresis.frames", hysteresis_frames, 1, false, 100000, true),
};
#undef MOCAPNET_FIELD

constexpr std::string_view kModeField = "filter";
constexpr FilterMode kModes[] = {FilterMode::kOff, FilterMode::kCausal, FilterMode::kOffline};

std::string Number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", v);
  return text;
}

Status CheckRange(const Field& f, double v) {
  const bool low = f.lo_open ? !(v > f.lo) : !(v >= f.lo);
  if (!std::isfinite(v) || low || v > f.hi || (f.integer && v != std::floor(v))) {
    return Status::InvalidArgument(std::string(f.name) + " must be " + (f.integer ? "an integer " : "") +
                                   (f.lo_open ? "> " : ">= ") + Number(f.lo) + " and <= " + Number(f.hi) +
                                   ", got " + Number(v));
  }
  return Status::Ok();
}

}  // namespace

const char* FilterModeName(FilterMode mode) {
  switch (mode) {
    case FilterMode::kOff: return "off";
    case FilterMode::kCausal: return "causal";
    case FilterMode::kOffline: return "offline";
  }
  return "?";
}

Status ValidateTemporalOptions(const TemporalOptions& options) {
  for (const Field& f : kFields) MOCAPNET_RETURN_IF_ERROR(CheckRange(f, f.get(options)));
  return Status::Ok();
}

Status SetTemporalOption(std::string_view field, std::string_view value, TemporalOptions* options) {
  if (field == kModeField) {
    for (FilterMode m : kModes) {
      if (value == FilterModeName(m)) {
        options->filter = m;
        return Status::Ok();
      }
    }
    return Status::InvalidArgument("filter must be off, causal or offline, got '" + std::string(value) + "'");
  }
  for (const Field& f : kFields) {
    if (f.name != field) continue;
    double v = 0;
    const auto [end, error] = std::from_chars(value.data(), value.data() + value.size(), v);
    if (error != std::errc() || end != value.data() + value.size() || value.empty()) {
      return Status::InvalidArgument(std::string(field) + ": '" + std::string(value) + "' is not a number");
    }
    MOCAPNET_RETURN_IF_ERROR(CheckRange(f, v));
    f.set(options, v);
    return Status::Ok();
  }
  return Status::InvalidArgument("unknown temporal option '" + std::string(field) + "'");
}

const std::vector<std::string_view>& TemporalOptionFields() {
  static const std::vector<std::string_view> names = [] {
    std::vector<std::string_view> n = {kModeField};
    for (const Field& f : kFields) n.push_back(f.name);
    return n;
  }();
  return names;
}

std::string TemporalOptionValue(const TemporalOptions& options, std::string_view field) {
  if (field == kModeField) return FilterModeName(options.filter);
  for (const Field& f : kFields) {
    if (f.name == field) return Number(f.get(options));
  }
  return "";
}

std::string DescribeTemporalOptions(const TemporalOptions& options) {
  std::string out;
  for (std::string_view name : TemporalOptionFields()) {
    if (!out.empty()) out += ' ';
    out += std::string(name) + "=" + TemporalOptionValue(options, name);
  }
  return out;
}

// ------------------------------------------------------------------ filters

namespace {
// The smoothing factor of a first-order low-pass at `cutoff` Hz for a step of dt seconds.
double Alpha(double cutoff, double dt) {
  const double tau = 1.0 / (2.0 * M_PI * cutoff);
  return 1.0 / (1.0 + tau / dt);
}
}  // namespace

double OneEuroFilter::Next(double x, double dt) {
  if (!started_) {
    started_ = true;
    y_ = x;
    dx_ = 0;
    return y_;
  }
  // The speed is measured against the previous output (the paper's choice),
  // so noise that the output has already rejected does not raise the cutoff.
  dx_ += Alpha(p_.d_cutoff, dt) * ((x - y_) / dt - dx_);
  y_ += Alpha(p_.min_cutoff + p_.beta * std::fabs(dx_), dt) * (x - y_);
  return y_;
}

double AngleFilter::Next(double degrees, double dt) {
  unwrapped_ = started_ ? unwrapped_ + std::remainder(degrees - unwrapped_, 360.0) : degrees;
  started_ = true;
  return Wrap(filter_.Next(unwrapped_, dt));
}

void AngleFilter::Reset() {
  started_ = false;
  filter_.Reset();
}

RowFilter::RowFilter(const TemporalOptions& options) {
  const Armature& a = CanonicalArmature();
  for (int c = 0; c < canonical::kChannelCount; ++c) {
    if (IsRotation(a.channel_types[c])) {
      slot_.push_back(-1 - static_cast<int>(angles_.size()));
      angles_.emplace_back(options.angles);
    } else {
      slot_.push_back(static_cast<int>(positions_.size()));
      positions_.emplace_back(options.position);
    }
  }
}

void RowFilter::Next(double* channels, double dt) {
  for (int c = 0; c < canonical::kChannelCount; ++c) {
    const int s = slot_[c];
    channels[c] = s >= 0 ? positions_[s].Next(channels[c], dt) : angles_[-1 - s].Next(channels[c], dt);
  }
}

// ---------------------------------------------------------- SequenceFilter

Result<SequenceFilter> SequenceFilter::Create(const TemporalOptions& options, double fps, const PoseModel& model) {
  MOCAPNET_RETURN_IF_ERROR(ValidateTemporalOptions(options));
  if (!(fps > 0 && fps <= kMaxFps)) {
    return Status::InvalidArgument("fps must be > 0 and <= " + Number(kMaxFps) + ", got " + Number(fps));
  }
  if (model.classes().empty()) return Status::InvalidArgument("the model has no pose classes");
  return SequenceFilter(options, fps, model);
}

SequenceFilter::SequenceFilter(const TemporalOptions& options, double fps, const PoseModel& model)
    : options_(options), fps_(fps), model_(&model), rows_(options) {}

void SequenceFilter::ChooseClasses(std::span<const Estimator::Heading> headings, std::span<int> classes) {
  for (size_t i = 0; i < headings.size(); ++i) {
    const Estimator::Heading& h = headings[i];
    if (h.result != FrameResult::kOk) {
      classes[i] = -1;
      continue;
    }
    const int nearest = model_->ClassOfHeading(h.degrees);
    if (current_ < 0) {
      current_ = nearest;
    } else if (nearest == current_) {
      outside_run_ = 0;
    } else if (++outside_run_ >= options_.hysteresis_frames ||
               model_->classes()[current_].DegreesOutside(h.degrees) > options_.hysteresis_degrees) {
      current_ = nearest;
      outside_run_ = 0;
    }
    classes[i] = current_;
  }
}

void SequenceFilter::Filter(std::span<PoseEstimate> estimates) {
  for (PoseEstimate& e : estimates) {
    if (e.result != FrameResult::kOk) {
      ++frames_since_output_;
      if (have_output_) {
        e.channels = last_output_;
        e.result = FrameResult::kFilled;
      }
      continue;
    }
    // A gap makes the step longer, so the filter follows a pose that moved meanwhile.
    const double dt = (frames_since_output_ + 1) / fps_;
    if (options_.filter == FilterMode::kCausal) rows_.Next(e.channels.data(), dt);
    last_output_ = e.channels;
    have_output_ = true;
    frames_since_output_ = 0;
  }
}

// ------------------------------------------------------------------ offline

namespace {

// Fills frames without an estimate: linear between the estimates around
// them (rotations along the shorter arc), the nearest estimate at the ends.
void FillMissing(std::span<PoseEstimate> estimates) {
  const Armature& a = CanonicalArmature();
  const int n = static_cast<int>(estimates.size());
  int previous = -1;
  for (int i = 0; i <= n; ++i) {
    if (i < n && estimates[i].result != FrameResult::kOk) continue;
    // Frames (previous, i) are missing.
    for (int m = previous + 1; m < i; ++m) {
      PoseEstimate& e = estimates[m];
      const PoseEstimate& from = estimates[previous >= 0 ? previous : i];
      const PoseEstimate& to = estimates[i < n ? i : previous];
      const double t = previous >= 0 && i < n ? static_cast<double>(m - previous) / (i - previous) : 0.0;
      for (int c = 0; c < canonical::kChannelCount; ++c) {
        const double x = from.channels[c], y = to.channels[c];
        e.channels[c] = IsRotation(a.channel_types[c]) ? Wrap(x + t * std::remainder(y - x, 360.0)) : x + t * (y - x);
      }
      e.result = FrameResult::kFilled;
    }
    previous = i;
  }
}

}  // namespace

void SmoothOffline(const TemporalOptions& options, double fps, std::span<PoseEstimate> estimates) {
  bool any = false;
  for (const PoseEstimate& e : estimates) any = any || e.result == FrameResult::kOk;
  if (!any) return;
  FillMissing(estimates);
  const double dt = 1.0 / fps;
  std::vector<std::array<double, canonical::kChannelCount>> forward(estimates.size());
  RowFilter forwards(options), backwards(options);
  for (size_t i = 0; i < estimates.size(); ++i) {
    forward[i] = estimates[i].channels;
    forwards.Next(forward[i].data(), dt);
  }
  const Armature& a = CanonicalArmature();
  for (size_t i = estimates.size(); i-- > 0;) {
    std::array<double, canonical::kChannelCount>& c = estimates[i].channels;
    backwards.Next(c.data(), dt);
    for (int k = 0; k < canonical::kChannelCount; ++k) {
      // The mean of the two passes; for rotations, the midpoint of the shorter arc.
      const double f = forward[i][k], b = c[k];
      c[k] = IsRotation(a.channel_types[k]) ? Wrap(f + 0.5 * std::remainder(b - f, 360.0)) : 0.5 * (f + b);
    }
  }
}

}  // namespace mocapnet
