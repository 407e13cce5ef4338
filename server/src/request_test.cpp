#include "request.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>

#include "testing.h"

namespace mocapnet::server {
namespace {

std::string ErrorOf(const Status& s) { return s.message(); }

TEST(RequestFields, NumbersAreCheckedForTypeRangeAndPresence) {
  const json r = json::parse(R"({"width": 1920, "height": -5, "fps": "30", "lambda": 1.5, "big": 1e308})");
  EXPECT_EQ(*IntegerField(r, "width", 1, 65536), 1920);
  EXPECT_EQ(ErrorOf(IntegerField(r, "height", 1, 65536).status()), "\"height\" is -5, expected a number in [1, 65536]");
  EXPECT_EQ(ErrorOf(NumberField(r, "fps", 0.1, 1000).status()), "\"fps\" is a string, expected a number");
  EXPECT_EQ(ErrorOf(IntegerField(r, "lambda", 0, 10).status()), "\"lambda\" is 1.5, expected a whole number");
  EXPECT_EQ(ErrorOf(NumberField(r, "missing", 0, 1).status()), "missing field \"missing\"");
  EXPECT_EQ(*NumberField(r, "missing", 0, 1, 0.5), 0.5);
  EXPECT_FALSE(NumberField(r, "big", 0, 1e6).ok());
}

TEST(RequestFrames, PeopleOpenPoseDocumentsAndEmptyFrames) {
  const testing::WalkFrames walk = testing::MakeWalkFrames(2);
  json request = {{"frames", json::array()}};
  request["frames"].push_back(testing::PersonJson(walk.people[0]));
  request["frames"].push_back({{"people", json::array()}});
  request["frames"].push_back({{"people", {{{"pose_keypoints_2d", walk.people[1].body}}}}});
  Result<std::vector<const json*>> values = FrameValues(request);
  ASSERT_TRUE(values.ok());
  Result<ParsedFrames> frames = ParseFrames(*values, {std::nullopt, Coordinates::kAuto, walk.camera, 0.1f});
  ASSERT_TRUE(frames.ok()) << frames.status().message();
  EXPECT_EQ(frames->source, (std::vector<int>{0, -1, 1}));
  EXPECT_EQ(frames->points[0].xyv, ToInternal(walk.people[0], walk.camera)->xyv);
}

TEST(RequestFrames, ErrorsNameTheFrameAndTheField) {
  const testing::WalkFrames walk = testing::MakeWalkFrames(2);
  auto error = [&](json frames, std::optional<KeypointFormat> format = std::nullopt) {
    const json request = {{"frames", frames}};
    Result<std::vector<const json*>> values = FrameValues(request);
    if (!values.ok()) return values.status().message();
    return ParseFrames(*values, {format, Coordinates::kAuto, walk.camera, 0.1f}).status().message();
  };
  json bad_value = testing::PersonJson(walk.people[0]);
  bad_value["body"][7] = "x";
  EXPECT_EQ(error({testing::PersonJson(walk.people[0]), bad_value}), "frames[1] body[7] is a string, expected a number");
  json short_body = testing::PersonJson(walk.people[0]);
  short_body["body"].erase(short_body["body"].begin(), short_body["body"].begin() + 3);
  EXPECT_NE(error({short_body, short_body}).find("frames[0] body: has 72 values"), std::string::npos)
      << error({short_body, short_body});
  json confidence = testing::PersonJson(walk.people[0]);
  confidence["body"][2] = 1.5;
  EXPECT_NE(error({confidence, confidence}).find("is a confidence of 1.5"), std::string::npos);
  json huge = testing::PersonJson(walk.people[0]);
  huge["body"][0] = 1e300;
  EXPECT_NE(error({huge, huge}).find("does not fit a float"), std::string::npos);
  EXPECT_NE(error(json::array({testing::PersonJson(walk.people[0])}), KeypointFormat::kCoco18).find("\"format\" coco18 has 54"),
            std::string::npos);
  EXPECT_EQ(error(json::array()), "\"frames\" is empty");
  EXPECT_EQ(error(json(3)), "\"frames\" is a number, expected an array of frames");
  EXPECT_EQ(error({json(2), json(3)}), "frames[0] is a number, expected an object");
  EXPECT_EQ(FrameValues(json::object()).status().message(), "missing field \"frames\" (a list of frames) or \"frame\"");
}

TEST(RequestFrames, OtherBodyFormats) {
  // A frame that shows both hips, from which COCO-18's mid-hip is derived
  // (which frame of the walk does is up to its random draws).
  const testing::WalkFrames walk = testing::MakeWalkFrames(16);
  const auto shows_hips = [](const DetectedPerson& p) { return p.body[3 * 9 + 2] > 0.1f && p.body[3 * 12 + 2] > 0.1f; };
  const auto person = std::find_if(walk.people.begin(), walk.people.end(), shows_hips);
  ASSERT_NE(person, walk.people.end());
  const std::vector<float>& b = person->body;
  // COCO-18 from BODY25: nose, neck, right arm, left arm, right leg (9-11), left leg (12-14), eyes, ears.
  const int coco18_from_body25[18] = {0, 1, 2, 3, 4, 5, 6, 7, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18};
  std::vector<float> coco18;
  for (int p : coco18_from_body25) coco18.insert(coco18.end(), b.begin() + 3 * p, b.begin() + 3 * p + 3);
  const json request = {{"frame", {{"body", coco18}}}};
  Result<ParsedFrames> frames = ParseFrames(*FrameValues(request), {KeypointFormat::kCoco18, Coordinates::kAuto, walk.camera, 0.1f});
  ASSERT_TRUE(frames.ok()) << frames.status().message();
  const Keypoints2D& k = frames->points[0];
  const Keypoints2D full = *ToInternal(*person, walk.camera);
  EXPECT_TRUE(k.visible(keypoints::kMidHip));  // derived from the hips
  EXPECT_NEAR(k.u(keypoints::kMidHip), full.u(keypoints::kMidHip), 0.02);
  EXPECT_FALSE(k.visible(keypoints::kLBigToe));
}


TEST(RequestFields, CoordinatesAndCameraAreCheckedNamingTheField) {
  EXPECT_EQ(*CoordinatesField(json::object()), Coordinates::kAuto);
  EXPECT_EQ(*CoordinatesField({{"coordinates", "normalized"}}), Coordinates::kNormalized);
  EXPECT_EQ(ErrorOf(CoordinatesField({{"coordinates", "metres"}}).status()),
            "\"coordinates\" is \"metres\", expected \"auto\", \"normalized\" or \"pixels\"");
  EXPECT_EQ(ErrorOf(CoordinatesField({{"coordinates", 1}}).status()),
            "\"coordinates\" is 1, expected \"auto\", \"normalized\" or \"pixels\"");

  EXPECT_EQ(CameraField(json::object(), 1920, 1080)->fx, Camera::ForFrame(1920, 1080).fx);
  EXPECT_NEAR(CameraField({{"camera", {{"fov", 80}}}}, 1920, 1080)->FovDegrees(), 80.0, 1e-9);
  Result<Camera> k = CameraField({{"camera", {{"fx", 1000}, {"fy", 1010}, {"cx", 900}, {"cy", 500}}}}, 1920, 1080);
  ASSERT_TRUE(k.ok()) << k.status().message();
  EXPECT_EQ(k->fy, 1010.0);
  EXPECT_EQ(k->cx, 900.0);
  const struct {
    json camera;
    std::string error;
  } cases[] = {
      {json(60), "\"camera\" is a number, expected an object: {\"fov\": degrees} or {\"fx\", \"fy\", \"cx\", \"cy\"}"},
      {{{"fov", 0}}, "camera: fov 0 is outside [1, 179] degrees"},
      {{{"fov", "wide"}}, "camera: \"fov\" is a string, expected a number"},
      {{{"fov", 60}, {"fx", 1000}}, "camera: give either \"fov\" or fx, fy, cx and cy, not both"},
      {{{"fx", 1000}, {"fy", 1000}, {"cx", 960}},
       "camera: without \"fov\", fx, fy, cx and cy are all needed: missing field \"cy\""},
      {{{"fx", -1}, {"fy", 1000}, {"cx", 960}, {"cy", 540}}, "camera: fx -1 is outside [1, 1e+06] pixels"},
      {{{"fx", 1000}, {"fy", 1000}, {"cx", 5000}, {"cy", 540}}, "camera: cx 5000 is outside the frame [0, 1920]"},
      {{{"zoom", 2}}, "camera \"zoom\" is not a camera field (fov, fx, fy, cx, cy)"},
  };
  for (const auto& c : cases) EXPECT_EQ(ErrorOf(CameraField({{"camera", c.camera}}, 1920, 1080).status()), c.error);
}

TEST(RequestFrames, NormalizedFramesAreScaledByTheFrameSize) {
  const testing::WalkFrames walk = testing::MakeWalkFrames(2);
  json request = {{"frames", json::array()}};
  for (const DetectedPerson& p : walk.people) {
    json person = testing::PersonJson(p);
    for (size_t k = 0; k + 2 < person["body"].size(); k += 3) {
      person["body"][k] = person["body"][k].get<double>() / walk.camera.width;
      person["body"][k + 1] = person["body"][k + 1].get<double>() / walk.camera.height;
    }
    person.erase("left_hand");
    person.erase("right_hand");
    request["frames"].push_back(person);
  }
  Result<ParsedFrames> frames = ParseFrames(*FrameValues(request), {std::nullopt, Coordinates::kAuto, walk.camera, 0.1f});
  ASSERT_TRUE(frames.ok()) << frames.status().message();
  DetectedPerson body_only = walk.people[1];
  body_only.left_hand.clear();
  body_only.right_hand.clear();
  const Keypoints2D expected = *ToInternal(body_only, walk.camera);
  for (int i = 0; i < keypoints::kInputSize; ++i) EXPECT_NEAR(frames->points[1].xyv[i], expected.xyv[i], 1e-5) << i;
  // Read as pixels the same values put the person at the top-left corner.
  Result<ParsedFrames> pixels = ParseFrames(*FrameValues(request), {std::nullopt, Coordinates::kPixels, walk.camera, 0.1f});
  ASSERT_TRUE(pixels.ok());
  EXPECT_LT(pixels->points[1].u(keypoints::kNeck), -0.5f);
}

TEST(RequestFrames, TheMediaPipeExampleRequestIsRead) {
  std::ifstream in(std::string(MOCAPNET_SOURCE_DIR) + "/proto/examples/mediapipe-request.json");
  const json request = json::parse(in, nullptr, false);
  ASSERT_TRUE(request.is_object());
  Result<Camera> camera = CameraField(request, request["width"], request["height"]);
  ASSERT_TRUE(camera.ok()) << camera.status().message();
  Result<ParsedFrames> frames = ParseFrames(*FrameValues(request), {*FormatField(request), *CoordinatesField(request),
                                                                    *camera, 0.1f});
  ASSERT_TRUE(frames.ok()) << frames.status().message();
  ASSERT_EQ(frames->points.size(), 3u);
  EXPECT_TRUE(frames->points[0].visible(keypoints::kLBigToe)) << "left foot index";
  EXPECT_TRUE(frames->points[0].visible(keypoints::kMidHip)) << "derived from the hips";
  EXPECT_NEAR(frames->points[0].v(keypoints::kMidHip), 0.0, 0.5) << "normalized, near the centre, not a corner";
}

}  // namespace
}  // namespace mocapnet::server
