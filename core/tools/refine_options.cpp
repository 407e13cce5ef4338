#include "refine_options.h"

#include "field_flags.h"
#include "model_options.h"

namespace mocapnet::tools {

namespace {

const FieldFlag kFlags[] = {
    {"--refine", "refine", "fit the networks' pose to the 2D keypoints (inverse kinematics): on or off"},
    {"--refine-iterations", "refine.iterations", "Levenberg-Marquardt iterations of the refinement at most"},
    {"--refine-loss", "refine.loss", "robust loss of the reprojection error: huber or cauchy"},
    {"--refine-loss-scale", "refine.loss_scale", "pixels beyond which a keypoint's error counts less than squared"},
    {"--refine-prior", "refine.prior", "pull toward the networks' angles, pixels per degree"},
    {"--refine-position-prior", "refine.position_prior", "pull toward the networks' root position, pixels per mm"},
    {"--refine-temporal", "refine.temporal", "pull toward the previous frame in sequences, relative to the prior"},
};

}  // namespace

namespace {
RefineOptions Defaults(bool enabled) {
  RefineOptions o;
  o.enabled = enabled;
  return o;
}
}  // namespace

void AddRefineOptions(Args* args, bool enabled) {
  const RefineOptions defaults = Defaults(enabled);
  for (const FieldFlag& f : kFlags) args->Option(f.option, 1, RefineOptionValue(defaults, f.field), f.help);
  args->Option("--limits", 1, "", "channel limits of the refinement (default: <models>/channel-limits.json)");
}

Result<RefineOptions> ParseRefineOptions(const Args& args, bool enabled) {
  return ParseFieldFlags<RefineOptions>(args, kFlags, Defaults(enabled), SetRefineOption);
}

Result<std::shared_ptr<const Refiner>> LoadRefiner(const Args& args, const RefineOptions& options,
                                                   const BodyProportions& proportions) {
  if (!options.enabled) return std::shared_ptr<const Refiner>();
  const std::string models = args.Has("--models") ? args.Get("--models") : DefaultModelsFolder();
  const std::string path = args.Has("--limits") ? args.Get("--limits") : models + "/channel-limits.json";
  Result<ChannelLimits> limits = ReadChannelLimits(path);
  if (!limits.ok()) return limits.status();
  return Refiner::Create(options, *limits, proportions);
}

std::string ProportionsChoice::Describe() const {
  if (estimate) return "auto";
  return given.canonical() ? "off" : FormatBodyProportions(given);
}

void AddProportionsOption(Args* args, const std::string& default_value) {
  args->Option("--proportions", 1, default_value,
               "the performer's segment lengths for the refinement's kinematics (the BVH stays on the\n"
               "                          canonical armature): off, auto (estimated from the sequence), a list\n"
               "                          such as thigh=1.1,shin=1.05,upper_arm=0.92 (segments: spine, neck,\n"
               "                          shoulder_width, upper_arm, forearm, hip_width, thigh, shin; others 1)\n"
               "                          or a JSON file of the same ({\"thigh\": 1.1})");
}

Result<ProportionsChoice> ParseProportions(const std::string& value) {
  ProportionsChoice choice;
  if (value == "off") return choice;
  if (value == "auto") {
    choice.estimate = true;
    return choice;
  }
  Result<BodyProportions> given = value.find('=') != std::string::npos ? ParseBodyProportions(value)
                                                                       : ReadBodyProportionsFile(value);
  if (!given.ok()) {
    if (given.status().code() == Status::Code::kNotFound || given.status().code() == Status::Code::kIoError) {
      return Status::InvalidArgument("'" + value.substr(0, 80) +
                                     "' is not off, auto, a list such as thigh=1.1,shin=1.05, nor a readable file");
    }
    return given.status();
  }
  choice.given = *given;
  return choice;
}

Result<ProportionsChoice> ParseProportionsOption(const Args& args, const RefineOptions& refine) {
  Result<ProportionsChoice> choice = ParseProportions(args.Get("--proportions"));
  if (!choice.ok()) return choice.status().WithContext("--proportions");
  if (!refine.enabled && args.Has("--proportions") && choice->Describe() != "off") {
    return Status::InvalidArgument("--proportions " + args.Get("--proportions").substr(0, 80) +
                                   " changes only the refinement: it needs --refine on");
  }
  if (!refine.enabled) return ProportionsChoice{};
  return choice;
}

}  // namespace mocapnet::tools
