// The refinement options of convert and eval (mocapnet/refine.h): one
// command-line option per RefineOptions field, defaults from RefineOptions{},
// and --limits, the channel limits file (default
// <models>/channel-limits.json, written by `mocapnet limits`).
#pragma once

#include <memory>

#include "args.h"
#include "mocapnet/refine.h"

namespace mocapnet::tools {

// `enabled` is the command's default for --refine (convert: on, eval: off).
void AddRefineOptions(Args* args, bool enabled);
// Errors name the option and the field: "--refine-iterations: refine.iterations must be ...".
Result<RefineOptions> ParseRefineOptions(const Args& args, bool enabled);
// The refiner of `options` with the limits of --limits (or the models
// folder's); null when options.enabled is false.
Result<std::shared_ptr<const Refiner>> LoadRefiner(const Args& args, const RefineOptions& options);

}  // namespace mocapnet::tools
