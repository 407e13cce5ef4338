#include "mocapnet/keypoint_io.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "keypoint_test_support.h"
#include "mocapnet/openpose_json.h"

namespace mocapnet {
namespace {

using namespace testing_keypoints;

TEST(ReadKeypointsTest, DispatchesOnThePath) {
  TempDir dir;
  const std::string json = dir.Write("one_000000000005_keypoints.json", SinglePersonDoc(5));
  const std::string csv = dir.Write("clip.CSV", Render(BodyCsv(2, 1.0)));
  const std::string txt = dir.Write("clip.txt", "hello");

  Result<std::vector<KeypointFrame>> frames = ReadFrames(dir.path(), 1920, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  ASSERT_EQ(frames->size(), 1u);
  EXPECT_EQ((*frames)[0].frame_number, 5);

  frames = ReadFrames(json, 1920, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  ASSERT_EQ(frames->size(), 1u);
  EXPECT_EQ((*frames)[0].frame_number, 5);

  frames = ReadFrames(csv, 1920, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  EXPECT_EQ(frames->size(), 2u);

  std::string m = ErrorOf(ReadFrames(txt, 1920, 1080).status());
  EXPECT_TRUE(Contains(m, txt + ": unknown keypoint input")) << m;
  m = ErrorOf(ReadFrames(dir.path() + "/missing.json", 1920, 1080).status());
  EXPECT_TRUE(Contains(m, "missing.json: no such file")) << m;
}

TEST(SelectMainPersonTest, PicksTheMostConfidentVisibleBody) {
  KeypointFrame frame;
  EXPECT_EQ(SelectMainPerson(frame), -1);

  DetectedPerson faint;  // many points, each below the threshold: counts 0
  faint.body = Triplets(25, 1, 1, 0.09f);
  DetectedPerson few;  // three confident points: 2.4
  few.body = Triplets(25, 1, 1, 0.0f);
  for (int i = 0; i < 3; ++i) few.body[3 * i + 2] = 0.8f;
  DetectedPerson some;  // 25 x 0.1 = 2.5, just at the threshold
  some.body = Triplets(25, 1, 1, 0.1f);

  frame.people = {faint};
  EXPECT_EQ(SelectMainPerson(frame), 0);
  frame.people = {faint, few};
  EXPECT_EQ(SelectMainPerson(frame), 1);
  frame.people = {faint, few, some};
  EXPECT_EQ(SelectMainPerson(frame), 2);
  frame.people = {few, few};
  EXPECT_EQ(SelectMainPerson(frame), 0) << "ties keep the first";
}

TEST(KeypointJsonTest, NormalizedOpenPoseValuesAreScaledByTheRule) {
  // OpenPose's --keypoint_scale 3 writes [0, 1]; a foot may leave the frame.
  std::vector<float> body;
  for (int i = 0; i < 25; ++i) body.insert(body.end(), {0.02f * i, 0.03f * i, 0.9f});
  body[3 * 2] = -0.05f;
  const std::string text = DocumentJson({PersonJson(body)});
  Result<KeypointInput> input = ParseKeypointJson(text, "n_000000000001_keypoints.json", {1000, 2000});
  ASSERT_TRUE(input.ok()) << input.status().ToString();
  EXPECT_EQ(input->coordinates, Coordinates::kNormalized);
  EXPECT_EQ(input->frames[0].frame_number, 1);
  EXPECT_NEAR(input->frames[0].people[0].body[6], -50.0f, 1e-3);
  EXPECT_NEAR(input->frames[0].people[0].body[7], 0.06f * 2000, 1e-3);
  Result<KeypointInput> pixels = ParseKeypointJson(text, "p.json", {1000, 2000, Coordinates::kPixels});
  ASSERT_TRUE(pixels.ok()) << pixels.status().ToString();
  EXPECT_FLOAT_EQ(pixels->frames[0].people[0].body[6], -0.05f);
}

}  // namespace
}  // namespace mocapnet
