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

Result<std::shared_ptr<const Refiner>> LoadRefiner(const Args& args, const RefineOptions& options) {
  if (!options.enabled) return std::shared_ptr<const Refiner>();
  const std::string models = args.Has("--models") ? args.Get("--models") : DefaultModelsDir();
  const std::string path = args.Has("--limits") ? args.Get("--limits") : models + "/channel-limits.json";
  Result<ChannelLimits> limits = ReadChannelLimits(path);
  if (!limits.ok()) return limits.status();
  return Refiner::Create(options, *limits);
}

}  // namespace mocapnet::tools
