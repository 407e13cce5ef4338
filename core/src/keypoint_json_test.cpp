#include "mocapnet/keypoint_json.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "keypoint_test_support.h"
#include "mocapnet/openpose_json.h"

namespace mocapnet {
namespace {

using namespace testing_keypoints;

TEST(OpenPoseJsonTest, NestingBeyondTheBoundIsRefusedNotRecursedInto) {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  EXPECT_TRUE(Contains(ErrorOf(ParseOpenPoseJson("{\"people\": " + deep + "}", "deep.json").status()),
                       "deep.json: JSON nested deeper than 64 levels"));
  const std::string at_bound = std::string(kMaxJsonDepth, '[') + "1" + std::string(kMaxJsonDepth, ']');
  EXPECT_TRUE(ParseJson(at_bound, "bound.json").ok());
  EXPECT_FALSE(ParseJson("[" + at_bound + "]", "beyond.json").ok());
  EXPECT_EQ(DescribeJsonValue(nlohmann::json::parse("[[1], 2]")), "an array of 2 values");
  EXPECT_EQ(DescribeJsonValue(nlohmann::json(std::string(100, 'a'))), "\"" + std::string(40, 'a') + "\"...");
  EXPECT_EQ(DescribeJsonValue(nlohmann::json(7)), "7");
}

// The byte bound counts what the parsed value holds at its peak: a large
// flat array costs its elements twice more (the vector's growth and
// nlohmann's destruction), while the same numbers in short arrays, as
// frames of keypoints hold them, do not.
TEST(OpenPoseJsonTest, TheByteBoundCountsTheCopiesOfALargeArray) {
  const auto zeros = [](int count) {
    std::string array = "[0";
    for (int i = 1; i < count; ++i) array += ",0";
    return array + "]";
  };
  const std::string flat = zeros(30000);
  std::string frames = "[" + zeros(75);
  for (int f = 1; f < 400; ++f) frames += "," + zeros(75);
  frames += "]";
  const size_t numbers = 30000 * sizeof(nlohmann::json);  // what the numbers take, in either document
  JsonLimits limits;
  limits.max_bytes = 2 * numbers;
  JsonLimit passed = JsonLimit::kNone;
  EXPECT_TRUE(ParseJson(frames, "frames.json", limits, &passed).ok());
  const Result<nlohmann::json> refused = ParseJson(flat, "flat.json", limits, &passed);
  EXPECT_EQ(passed, JsonLimit::kBytes);
  EXPECT_TRUE(Contains(ErrorOf(refused.status()), "flat.json: parsed, the document would take more than"));
  limits.max_bytes = 3 * numbers + 4096;  // the numbers, and two copies of the one array
  EXPECT_TRUE(ParseJson(flat, "flat.json", limits, &passed).ok());
}

}  // namespace
}  // namespace mocapnet
