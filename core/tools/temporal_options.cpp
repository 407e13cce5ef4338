#include "temporal_options.h"

#include "field_flags.h"

namespace mocapnet::tools {

namespace {

const FieldFlag kFlags[] = {
    {"--filter", "filter", "temporal filter: off, causal (One Euro, no look-ahead) or offline (zero-lag, whole sequence)"},
    {"--min-cutoff", "filter.min_cutoff", "One Euro cutoff of rotations when still, Hz (lower: less jitter)"},
    {"--beta", "filter.beta", "One Euro cutoff increase per degree/s of rotation speed (higher: less lag)"},
    {"--d-cutoff", "filter.d_cutoff", "One Euro cutoff of the rotation speed estimate, Hz"},
    {"--position-min-cutoff", "filter.position_min_cutoff", "One Euro cutoff of the root position when still, Hz"},
    {"--position-beta", "filter.position_beta", "One Euro cutoff increase per mm/s of root speed"},
    {"--position-d-cutoff", "filter.position_d_cutoff", "One Euro cutoff of the root speed estimate, Hz"},
    {"--hysteresis", "hysteresis.degrees",
     "degrees beyond the back/front sector boundary at which the class switches at once"},
    {"--hysteresis-frames", "hysteresis.frames",
     "consecutive frames past the boundary after which it switches anyway (1 and --hysteresis 0: per frame)"},
};

TemporalOptions Defaults(FilterMode default_filter) {
  TemporalOptions o;
  o.filter = default_filter;
  return o;
}

}  // namespace

void AddTemporalOptions(Args* args, FilterMode default_filter, bool with_mode) {
  const TemporalOptions defaults = Defaults(default_filter);
  for (const FieldFlag& f : kFlags) {
    if (with_mode || f.field != "filter") args->Option(f.option, 1, TemporalOptionValue(defaults, f.field), f.help);
  }
}

Result<TemporalOptions> ParseTemporalOptions(const Args& args, FilterMode default_filter) {
  return ParseFieldFlags<TemporalOptions>(args, kFlags, Defaults(default_filter), SetTemporalOption);
}

}  // namespace mocapnet::tools
