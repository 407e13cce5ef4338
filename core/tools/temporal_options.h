// The temporal filter options of convert and eval (mocapnet/temporal.h):
// one command-line option per TemporalOptions field, defaults from
// TemporalOptions{}.
#pragma once

#include "args.h"
#include "mocapnet/temporal.h"

namespace mocapnet::tools {

// `default_filter` replaces the default filter mode in --help and parsing;
// without with_mode there is no --filter option (eval scores every mode).
void AddTemporalOptions(Args* args, FilterMode default_filter, bool with_mode = true);
// Errors name the option and the field: "--min-cutoff: filter.min_cutoff must be > 0 ...".
Result<TemporalOptions> ParseTemporalOptions(const Args& args, FilterMode default_filter);

}  // namespace mocapnet::tools
