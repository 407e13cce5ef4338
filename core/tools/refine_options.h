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
// folder's) and `proportions`; null when options.enabled is false.
Result<std::shared_ptr<const Refiner>> LoadRefiner(const Args& args, const RefineOptions& options,
                                                   const BodyProportions& proportions = {});

// convert's --proportions: off (the canonical lengths), auto (estimated per
// person from the sequence, Refiner::EstimateProportions), a list
// "thigh=1.1,shin=1.05" or a JSON file of the same (proportions.h).
struct ProportionsChoice {
  bool estimate = false;
  BodyProportions given;  // canonical for off and auto
  std::string Describe() const;  // "off", "auto", or the list
};
void AddProportionsOption(Args* args, const std::string& default_value);
// Errors name the option: "--proportions: proportions.thigh must be ...".
// Proportions other than off with --refine off are refused when given
// explicitly (they only change the refinement).
Result<ProportionsChoice> ParseProportionsOption(const Args& args, const RefineOptions& refine);
// One value of --proportions (also a value of a list file's path).
Result<ProportionsChoice> ParseProportions(const std::string& value);

}  // namespace mocapnet::tools
