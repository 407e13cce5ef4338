// Where the programs find their trained models when not told (--models):
// one rule for `mocapnet`, `mocapnet-server` and their tests. The first of
//
//   1. $MOCAPNET_MODELS, if set and not empty (what the container image
//      sets; an explicit choice, taken as given even if it holds no model,
//      so that a wrong path fails naming it);
//   2. ./models, if it holds a model (a lambda-<L>/manifest.json): a
//      checkout or an unpacked release worked in;
//   3. models/ beside the binary's folder (<prefix>/bin/mocapnet ->
//      <prefix>/models), if it holds a model: an installed tree run from
//      anywhere;
//   4. the models/ of the source tree the binary was built from (a build
//      run from anywhere; it may not exist, and then loading names it).
//
// A model is a folder lambda-<L>/ with a manifest.json (pose_model.h);
// every program loads the lambda it is asked for (the server: all of them)
// from the folder chosen.
//
// Thread safety: pure functions; DefaultModelsFolder reads the environment
// and the file system.
#pragma once

#include <filesystem>
#include <string>

namespace mocapnet {

inline constexpr const char* kModelsFolderEnv = "MOCAPNET_MODELS";

// The places of the rule, made explicit so that it can be tested.
struct ModelsFolderPlaces {
  std::string env;                   // $MOCAPNET_MODELS, "" when unset
  std::filesystem::path working;     // the working directory ("" : relative paths)
  std::filesystem::path executable;  // the running binary, "" when unknown
  std::filesystem::path source;      // the source tree's models/
};

// Whether `folder` holds at least one lambda-<L>/manifest.json.
bool HoldsModel(const std::filesystem::path& folder);
// The rule above over `places`.
std::string ChooseModelsFolder(const ModelsFolderPlaces& places);
// The rule for this process: its environment, ./models, /proc/self/exe,
// the source tree it was built from.
std::string DefaultModelsFolder();

}  // namespace mocapnet
