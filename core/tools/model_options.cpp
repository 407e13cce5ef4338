#include "model_options.h"

#include <cstdio>
#include <filesystem>

namespace mocapnet::tools {

std::string LambdaText(double lambda) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f", lambda);
  return text;
}

std::string ModelDir(const std::string& models, double lambda) { return models + "/lambda-" + LambdaText(lambda); }

void AddModelOptions(Args* args) {
  args->Option("--models", 1, "", "folder of lambda-<L>/ model directories (default: $MOCAPNET_MODELS, else the "
                                  "first holding a model of ./models, models/ beside bin/, the source tree's models/)")
      .Option("--lambda", 1, LambdaText(kDefaultLambda), "which model: 1.0 (larger, more accurate) or 2.0 (faster)")
      .Option("--weights", 1, std::string(WeightKindName(kServingWeights)),
              "how the networks hold their weights: fp32, bf16 or int8 (models/README.md, \"Lighter weights\")");
}

Result<WeightKind> WeightsOption(const Args& args) { return ParseWeightKind(args.Get("--weights"), "--weights"); }

Result<std::shared_ptr<const PoseModel>> LoadModel(const Args& args) {
  Result<double> lambda = args.Number("--lambda", kMinLambda, kMaxLambda);
  if (!lambda.ok()) return lambda.status();
  Result<WeightKind> weights = WeightsOption(args);
  if (!weights.ok()) return weights.status();
  const std::string models = args.Has("--models") ? args.Get("--models") : DefaultModelsFolder();
  const std::string dir = ModelDir(models, *lambda);
  if (!std::filesystem::exists(dir + "/manifest.json")) {
    return Status::NotFound(dir + ": no model for lambda " + args.Get("--lambda") + " (expected " + dir +
                            "/manifest.json)");
  }
  return PoseModel::Load(dir, *weights);
}

}  // namespace mocapnet::tools
