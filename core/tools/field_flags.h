// Command-line options that each set one named field of an options struct
// (temporal_options.cpp, refine_options.cpp): the table type and its parser.
#pragma once

#include <span>
#include <string>
#include <string_view>

#include "args.h"

namespace mocapnet::tools {

struct FieldFlag {
  const char* option;      // "--min-cutoff"
  std::string_view field;  // "filter.min_cutoff"
  const char* help;
};

// `defaults` with every given flag set through `set` (SetTemporalOption, ...);
// errors name the option and the field: "--min-cutoff: filter.min_cutoff must be > 0 ...".
template <class Options>
Result<Options> ParseFieldFlags(const Args& args, std::span<const FieldFlag> flags, Options options,
                                Status (*set)(std::string_view, std::string_view, Options*)) {
  for (const FieldFlag& f : flags) {
    if (!args.Has(f.option)) continue;  // also options the command did not declare
    if (Status s = set(f.field, args.Get(f.option), &options); !s.ok()) {
      return Status::InvalidArgument(std::string(f.option) + ": " + s.message());
    }
  }
  return options;
}

}  // namespace mocapnet::tools
