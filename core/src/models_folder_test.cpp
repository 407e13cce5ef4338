#include "mocapnet/models_folder.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace mocapnet {
namespace {

namespace fs = std::filesystem;

// A scratch tree: <root>/work (the working directory), <root>/prefix/bin/mocapnet
// (an installed binary), <root>/source/models; each models/ made on demand.
class ModelsFolderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("mocapnet_models_folder_" + std::to_string(::getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_ / "work");
    fs::create_directories(root_ / "prefix" / "bin");
    places_ = {"", root_ / "work", root_ / "prefix" / "bin" / "mocapnet", root_ / "source" / "models"};
  }
  void TearDown() override { fs::remove_all(root_); }

  // `folder`/lambda-1.0/, with its manifest if `manifest`.
  static void AddModel(const fs::path& folder, bool manifest = true) {
    fs::create_directories(folder / "lambda-1.0");
    if (manifest) std::ofstream(folder / "lambda-1.0" / "manifest.json") << "{}";
  }

  fs::path root_;
  ModelsFolderPlaces places_;
};

TEST_F(ModelsFolderTest, AFolderHoldsAModelOnlyWithALambdaFoldersManifest) {
  EXPECT_FALSE(HoldsModel(root_ / "absent"));
  AddModel(root_ / "empty", false);
  EXPECT_FALSE(HoldsModel(root_ / "empty")) << "lambda-1.0/ without manifest.json";
  fs::create_directories(root_ / "other" / "weights");
  std::ofstream(root_ / "other" / "weights" / "manifest.json") << "{}";
  EXPECT_FALSE(HoldsModel(root_ / "other")) << "not a lambda-<L> folder";
  AddModel(root_ / "full");
  EXPECT_TRUE(HoldsModel(root_ / "full"));
}

TEST_F(ModelsFolderTest, TheEnvironmentWinsEvenWhereItHoldsNoModel) {
  AddModel(root_ / "work" / "models");
  places_.env = "/nowhere/models";
  EXPECT_EQ(ChooseModelsFolder(places_), "/nowhere/models") << "so that loading fails naming it";
}

TEST_F(ModelsFolderTest, TheWorkingFoldersModelsComeBeforeTheInstalledOnes) {
  AddModel(root_ / "work" / "models");
  AddModel(root_ / "prefix" / "models");
  EXPECT_EQ(ChooseModelsFolder(places_), (root_ / "work" / "models").string());
}

TEST_F(ModelsFolderTest, AWorkingModelsFolderWithoutAModelIsPassedOver) {
  AddModel(root_ / "work" / "models", false);
  AddModel(root_ / "prefix" / "models");
  EXPECT_EQ(ChooseModelsFolder(places_), (root_ / "prefix" / "models").string()) << "models/ beside bin/";
}

TEST_F(ModelsFolderTest, TheSourceTreesModelsAreTheLastPlace) {
  EXPECT_EQ(ChooseModelsFolder(places_), (root_ / "source" / "models").string());
  places_.executable.clear();  // unknown
  EXPECT_EQ(ChooseModelsFolder(places_), (root_ / "source" / "models").string());
}

TEST_F(ModelsFolderTest, ThisProcessFindsTheShippedModels) {
  // The test runs in the build tree with $MOCAPNET_MODELS unset (ctest), or
  // set by whoever runs it; either way the folder it names holds a model.
  EXPECT_TRUE(HoldsModel(DefaultModelsFolder())) << DefaultModelsFolder();
}

}  // namespace
}  // namespace mocapnet
