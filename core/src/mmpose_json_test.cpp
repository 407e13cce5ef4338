#include "mocapnet/mmpose_json.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "keypoint_test_support.h"
#include "mocapnet/keypoint_io.h"

namespace mocapnet {
namespace {

using namespace testing_keypoints;

std::string MmposeInstance(int points, double x0, double score) {
  nlohmann::json kp = nlohmann::json::array(), sc = nlohmann::json::array();
  for (int i = 0; i < points; ++i) {
    kp.push_back({x0 + i, 2 * x0 + i});
    sc.push_back(score);
  }
  return nlohmann::json({{"keypoints", kp}, {"keypoint_scores", sc}, {"bbox", {{0, 0, 10, 10}}}, {"bbox_score", 0.9}})
      .dump();
}

TEST(MmposeJsonTest, ReadsAVideosFramesAndInstances) {
  const std::string text = "[{\"frame_id\": 4, \"instances\": [" + MmposeInstance(133, 100, 0.5) + "," +
                           MmposeInstance(17, 300, 1.2) + "]}, {\"frame_id\": 5, \"instances\": []}]";
  Result<KeypointInput> input = ParseKeypointJson(text, "rtm.json", {1920, 1080});
  ASSERT_TRUE(input.ok()) << input.status().ToString();
  EXPECT_EQ(input->coordinates, Coordinates::kPixels);
  ASSERT_EQ(input->frames.size(), 2u);
  EXPECT_EQ(input->frames[0].frame_number, 4);
  EXPECT_TRUE(input->frames[1].people.empty());
  ASSERT_EQ(input->frames[0].people.size(), 2u);
  const DetectedPerson& whole = input->frames[0].people[0];
  EXPECT_EQ(whole.format, KeypointFormat::kCocoWholeBody);
  ASSERT_EQ(whole.body.size(), 399u);
  EXPECT_FLOAT_EQ(whole.body[3 * 91], 191.0f) << "x of point 91 (left hand wrist)";
  EXPECT_FLOAT_EQ(whole.body[3 * 91 + 1], 291.0f);
  EXPECT_FLOAT_EQ(whole.body[3 * 91 + 2], 0.5f);
  EXPECT_EQ(input->frames[0].people[1].format, KeypointFormat::kCoco17);
  EXPECT_FLOAT_EQ(input->frames[0].people[1].body[2], 1.0f) << "a SimCC score above 1 counts as 1";
}

TEST(MmposeJsonTest, ReadsAnImagesInstanceList) {
  Result<KeypointInput> input = ParseKeypointJson("[" + MmposeInstance(26, 50, 0.9) + "]", "img.json", {640, 480});
  ASSERT_TRUE(input.ok()) << input.status().ToString();
  ASSERT_EQ(input->frames.size(), 1u);
  EXPECT_EQ(input->frames[0].people[0].format, KeypointFormat::kHalpe26);
  Result<KeypointInput> empty = ParseKeypointJson("[]", "none.json", {640, 480});
  ASSERT_TRUE(empty.ok()) << empty.status().ToString();
  ASSERT_EQ(empty->frames.size(), 1u);
  EXPECT_TRUE(empty->frames[0].people.empty()) << "an image without people";
}

TEST(MmposeJsonTest, MalformedPredictionsNameFrameInstanceAndField) {
  const struct {
    std::string text, error;
  } cases[] = {
      {"[{\"instances\": 3}]", "m.json frame 0 instances: is a number, expected an array"},
      {"[{\"instances\": [], \"frame_id\": -2}]", "m.json frame 0 frame_id: is -2, expected a non-negative integer"},
      {"[{\"instances\": [{\"keypoint_scores\": []}]}]", "m.json frame 0 instance 0: no \"keypoints\" array"},
      {"[{\"keypoints\": [[1, 2]], \"keypoint_scores\": [0.5, 0.5]}]",
       "m.json instance 0: 2 keypoint_scores for 1 keypoints, expected one score per keypoint"},
      {"[{\"keypoints\": [[1, 2]], \"keypoint_scores\": [0.5]}]",
       "m.json instance 0 keypoints: has 1 points, expected 25 (body25), 18 (coco18), 17 (coco17), 57 (internal), "
       "26 (halpe26), 133 (coco-wholebody) or 33 (mediapipe33)"},
      {"[3]", "m.json instance 0: is a number, expected an object"},
  };
  for (const auto& c : cases) EXPECT_EQ(ErrorOf(ParseKeypointJson(c.text, "m.json", {100, 100}).status()), c.error);
  nlohmann::json doc = nlohmann::json::parse("[" + MmposeInstance(17, 10, 0.5) + "]");
  doc[0]["keypoints"][3] = {1, 2, 3};
  EXPECT_EQ(ErrorOf(ParseKeypointJson(doc.dump(), "m.json", {100, 100}).status()),
            "m.json instance 0 keypoints[3] is an array of 3 values, expected [x, y]");
  doc[0]["keypoints"][3] = {1, "y"};
  EXPECT_EQ(ErrorOf(ParseKeypointJson(doc.dump(), "m.json", {100, 100}).status()),
            "m.json instance 0 keypoints[3][1] is a string, expected a number");
  doc[0]["keypoints"][3] = {1, 2};
  doc[0]["keypoint_scores"][5] = -0.5;
  EXPECT_EQ(ErrorOf(ParseKeypointJson(doc.dump(), "m.json", {100, 100}).status()),
            "m.json instance 0 keypoint_scores[5] is -0.5, expected >= 0");
}

}  // namespace
}  // namespace mocapnet
