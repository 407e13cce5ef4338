#include "mocapnet/pose_model.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <random>

#include "mocapnet/estimator.h"
#include "mocapnet/offline/dataset.h"
#include "mocapnet/offline/procedural.h"
#include "mocapnet/tensor_file.h"
#include "test_models.h"

namespace mocapnet {
namespace {

namespace fs = std::filesystem;
using namespace testing_models;  // NOLINT: test fixtures

class PoseModelFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mocapnet_model_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Dir() const { return dir_.string(); }
  fs::path dir_;
};

TEST(PoseModel, WidthsFollowLambda) {
  EXPECT_EQ(AngleHiddenWidth(1.0), 220);
  EXPECT_EQ(AngleHiddenWidth(2.0), 110);
  EXPECT_NEAR(AngleBankShape(1, 1.0).EncoderParameterCount(), 263e3, 3e3);
  EXPECT_NEAR(AngleBankShape(1, 1.5).EncoderParameterCount(), 154e3, 3e3);
  EXPECT_NEAR(AngleBankShape(1, 3.0).EncoderParameterCount(), 66e3, 3e3);
}

TEST(PoseModel, RootTargetRoundTrips) {
  double channels[3] = {-250.0, 120.0, 3200.0};
  const std::array<float, 3> t = EncodeRootTarget(channels, 0.07f, -0.04f);
  double back[3];
  DecodeRootTarget(t.data(), 0.07f, -0.04f, back);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(back[k], channels[k], 1e-3 * std::fabs(channels[k]) + 1e-3);
  const float wild[3] = {1e30f, -1e30f, 0.0f};  // inverse depth 0 is clamped, never infinite
  DecodeRootTarget(wild, 0, 0, back);
  for (double v : back) EXPECT_TRUE(std::isfinite(v));
}

TEST_F(PoseModelFiles, SaveLoadIsExactAfterTheFloat16Rounding) {
  const auto model = SmallModel();
  ASSERT_TRUE(model->Save(Dir()).ok());
  Result<std::shared_ptr<const PoseModel>> loaded = PoseModel::Load(Dir());
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ((*loaded)->classes().size(), 2u);
  EXPECT_EQ((*loaded)->classes()[1].angle_channels, (std::vector<int>{3, 4, 5, 10, 20}));
  EXPECT_DOUBLE_EQ((*loaded)->classes()[0].constants[40], 12.5);
  // Saving the loaded model again gives the same bytes: nothing is lost twice.
  const fs::path again = dir_ / "again";
  ASSERT_TRUE((*loaded)->Save(again.string()).ok());
  for (const char* f : {"A.mnt", "B.mnt", "C.mnt"}) {
    std::ifstream a(dir_ / f, std::ios::binary), b(again / f, std::ios::binary);
    const std::string sa((std::istreambuf_iterator<char>(a)), {}), sb((std::istreambuf_iterator<char>(b)), {});
    EXPECT_EQ(sa, sb) << f;
  }
  // The weights are the float16 roundings of the originals.
  const auto w0 = model->classes()[0].angles.ExportParameters().weights[0];
  const auto w1 = (*loaded)->classes()[0].angles.ExportParameters().weights[0];
  ASSERT_EQ(w0.size(), w1.size());
  for (size_t i = 0; i < w0.size(); i += 97) EXPECT_EQ(w1[i], HalfToFloat(FloatToHalf(w0[i])));
}

TEST_F(PoseModelFiles, RefusesDamagedOrMismatchedFiles) {
  ASSERT_TRUE(SmallModel()->Save(Dir()).ok());
  const fs::path b = dir_ / "B.mnt";
  {
    std::fstream f(b, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(5000);
    f.put('\x7f');
  }
  Result<std::shared_ptr<const PoseModel>> flipped = PoseModel::Load(Dir());
  ASSERT_FALSE(flipped.ok());
  EXPECT_NE(flipped.status().message().find("B.mnt"), std::string::npos) << flipped.status().message();

  ASSERT_TRUE(SmallModel()->Save(Dir()).ok());
  fs::resize_file(dir_ / "C.mnt", fs::file_size(dir_ / "C.mnt") - 10);
  EXPECT_FALSE(PoseModel::Load(Dir()).ok());

  // Files of another lambda under this manifest: shapes disagree.
  ASSERT_TRUE(SmallModel()->Save(Dir()).ok());
  const fs::path other = dir_ / "other";
  ASSERT_TRUE(SmallModel(3.0)->Save(other.string()).ok());
  fs::copy_file(other / "B.mnt", b, fs::copy_options::overwrite_existing);
  EXPECT_FALSE(PoseModel::Load(Dir()).ok());

  ASSERT_TRUE(SmallModel()->Save(Dir()).ok());
  std::ofstream(dir_ / "manifest.json") << "{\"format\": \"mocapnet-model\", \"version\": 1";
  Result<std::shared_ptr<const PoseModel>> truncated = PoseModel::Load(Dir());
  ASSERT_FALSE(truncated.ok());
  EXPECT_NE(truncated.status().message().find("manifest.json"), std::string::npos);
  EXPECT_EQ(PoseModel::Load((dir_ / "missing").string()).status().code(), Status::Code::kNotFound);
}

// Found with fuzz/model_fuzz.cpp (which crashes on them without the fix):
// a manifest whose "format" or armature "name" is not a string made Load
// throw nlohmann's type_error instead of returning Corrupt.
TEST_F(PoseModelFiles, ManifestFieldsOfTheWrongTypeAreCorruptNotAnException) {
  ASSERT_TRUE(SmallModel()->Save(Dir()).ok());
  std::ofstream(dir_ / "manifest.json") << "{\"format\": 5}";
  Result<std::shared_ptr<const PoseModel>> m = PoseModel::Load(Dir());
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("not a mocapnet model manifest"), std::string::npos) << m.status().message();
  std::ofstream(dir_ / "manifest.json")
      << "{\"format\": \"mocapnet-model\", \"version\": 1, \"lambda\": 4, \"armature\": {\"name\": [1]}}";
  m = PoseModel::Load(Dir());
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("another armature"), std::string::npos) << m.status().message();
}

// nlohmann's get<int>() and get<uint32_t>() wrap: 2^32 + 4 encoders read
// as 4, and a CRC recorded plus 2^32 matched. Each such manifest must be
// refused, and the unchanged manifest still load.
TEST_F(PoseModelFiles, ManifestIntegersBeyondTheirRangeAreCorruptNotWrapped) {
  ASSERT_TRUE(SmallModel()->Save(Dir()).ok());
  const fs::path path = dir_ / "manifest.json";
  std::ifstream in(path);
  const nlohmann::json saved = nlohmann::json::parse(in);
  ASSERT_TRUE(PoseModel::Load(Dir()).ok());
  const uint64_t wrap = uint64_t{1} << 32;
  auto refused = [&](const std::function<void(nlohmann::json*)>& change) {
    nlohmann::json m = saved;
    change(&m);
    std::ofstream(path) << m.dump();
    Result<std::shared_ptr<const PoseModel>> loaded = PoseModel::Load(Dir());
    return !loaded.ok() && loaded.status().code() == Status::Code::kCorrupt;
  };
  EXPECT_TRUE(refused([&](nlohmann::json* m) { (*m)["version"] = wrap + 1; }));
  EXPECT_TRUE(refused([&](nlohmann::json* m) {
    auto& crc = (*m)["orientation"]["crc32c"];
    crc = crc.get<uint64_t>() + wrap;
  }));
  EXPECT_TRUE(refused([&](nlohmann::json* m) {
    auto& encoders = (*m)["orientation"]["network"]["encoders"];
    encoders = encoders.get<uint64_t>() + wrap;
  }));
  EXPECT_TRUE(refused([&](nlohmann::json* m) { (*m)["orientation"]["network"]["widths"][0] = -1; }));
  EXPECT_FALSE(refused([](nlohmann::json*) {}));
}

TEST(Estimator, BatchEqualsSingleFramesAndNeverNaN) {
  const Estimator estimator(SmallModel());
  const std::vector<Keypoints2D> frames = WalkKeypoints(40);
  Estimator::Workspace ws;
  std::vector<PoseEstimate> batch(frames.size());
  estimator.Estimate(frames, batch, &ws);
  for (size_t i = 0; i < frames.size(); ++i) {
    const PoseEstimate one = estimator.EstimateOne(frames[i], &ws);
    EXPECT_EQ(one.result, FrameResult::kOk);
    EXPECT_EQ(one.class_index, batch[i].class_index);
    for (int c = 0; c < canonical::kChannelCount; ++c) {
      ASSERT_EQ(one.channels[c], batch[i].channels[c]) << "frame " << i << " channel " << c;
      ASSERT_TRUE(std::isfinite(one.channels[c]));
    }
    EXPECT_DOUBLE_EQ(one.channels[40], 12.5);  // a constant channel
  }
}

TEST(Estimator, TooFewPointsIsReportedWithAFiniteFallback) {
  const Estimator estimator(SmallModel());
  Estimator::Workspace ws;
  Keypoints2D k = WalkKeypoints(1)[0];
  k.Hide(keypoints::kMidHip);
  const PoseEstimate e = estimator.EstimateOne(k, &ws);
  EXPECT_EQ(e.result, FrameResult::kTooFewPoints);
  for (double v : e.channels) EXPECT_TRUE(std::isfinite(v));
  Keypoints2D few;
  few.Set(keypoints::kNeck, 0.0f, -0.1f);
  few.Set(keypoints::kMidHip, 0.0f, 0.0f);
  EXPECT_EQ(estimator.EstimateOne(few, &ws).result, FrameResult::kTooFewPoints);
}

}  // namespace
}  // namespace mocapnet
