#include "mocapnet/openpose_names.h"

#include <gtest/gtest.h>

#include <string>

#include "keypoint_test_support.h"
#include "mocapnet/openpose_json.h"

namespace mocapnet {
namespace {

using namespace testing_keypoints;

TEST(OpenPoseJsonTest, FrameNumberFromTheName) {
  const std::string doc = DocumentJson({});
  struct Case {
    std::string source;
    int frame;
  } cases[] = {{"clip.json", 0},
               {"/a/b/video_000000000012_keypoints.json", 12},
               {"cam2_7_keypoints.json", 7},
               {"IMG0034_keypoints.json", 34},
               {"/data/run_12/keypoints.json", 0},
               {"stdin", 0}};
  for (const Case& c : cases) {
    Result<KeypointFrame> frame = ParseOpenPoseJson(doc, c.source);
    ASSERT_TRUE(frame.ok()) << c.source << ": " << frame.status().ToString();
    EXPECT_EQ(frame->frame_number, c.frame) << c.source;
  }
  EXPECT_TRUE(Contains(ErrorOf(ParseOpenPoseJson(doc, "v_99999999999_keypoints.json").status()), "does not fit"));
}

}  // namespace
}  // namespace mocapnet
