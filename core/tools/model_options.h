// Where the tools find trained models: --models DIR (a folder of
// lambda-<L>/ directories; default: DefaultModelsFolder, models_folder.h)
// and --lambda L; how they hold them: --weights.
#pragma once

#include <memory>
#include <string>

#include "args.h"
#include "mocapnet/models_folder.h"
#include "mocapnet/pose_model.h"

namespace mocapnet::tools {

// L with one decimal, as the model folders are named: "1.0".
std::string LambdaText(double lambda);
// "<models>/lambda-<L with one decimal>".
std::string ModelDir(const std::string& models, double lambda);
void AddModelOptions(Args* args);
// --weights parsed; InvalidArgument naming the flag and the value.
Result<WeightKind> WeightsOption(const Args& args);
Result<std::shared_ptr<const PoseModel>> LoadModel(const Args& args);

}  // namespace mocapnet::tools
