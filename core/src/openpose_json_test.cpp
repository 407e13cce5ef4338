#include "mocapnet/openpose_json.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "keypoint_test_support.h"

namespace mocapnet {
namespace {

using namespace testing_keypoints;

TEST(OpenPoseJsonTest, ReadsABody25FileAndItsFrameNumber) {
  TempDir dir;
  std::vector<float> body(75, 0.0f);
  body[0] = 960.0f + static_cast<float>(kCamera.fx) * 0.1f;  // nose at u = 0.1, v = 0
  body[1] = 540.0f;
  body[2] = 0.8f;
  const std::string path = dir.Write("clip_000000000042_keypoints.json", DocumentJson({PersonJson(body)}));
  Result<KeypointFrame> frame = ReadOpenPoseJsonFile(path);
  ASSERT_TRUE(frame.ok()) << frame.status().ToString();
  EXPECT_EQ(frame->frame_number, 42);
  ASSERT_EQ(frame->people.size(), 1u);
  const DetectedPerson& p = frame->people[0];
  EXPECT_EQ(p.format, KeypointFormat::kBody25);
  EXPECT_EQ(p.body, body);
  EXPECT_TRUE(p.left_hand.empty());
  EXPECT_TRUE(p.right_hand.empty());
  Result<Keypoints2D> k = ToInternal(p, kCamera);
  ASSERT_TRUE(k.ok());
  EXPECT_NEAR(k->u(0), 0.1f, kTolerance);
  EXPECT_NEAR(k->v(0), 0.0f, kTolerance);
  EXPECT_TRUE(k->visible(0));
}

TEST(OpenPoseJsonTest, DetectsTheFormatFromTheValueCount) {
  const std::pair<int, KeypointFormat> cases[] = {{25, KeypointFormat::kBody25},
                                                  {18, KeypointFormat::kCoco18},
                                                  {17, KeypointFormat::kCoco17},
                                                  {57, KeypointFormat::kInternal},
                                                  {26, KeypointFormat::kHalpe26},
                                                  {133, KeypointFormat::kCocoWholeBody},
                                                  {33, KeypointFormat::kMediaPipe33}};
  for (const auto& [points, format] : cases) {
    Result<KeypointFrame> frame = ParseOpenPoseJson(DocumentJson({PersonJson(Triplets(points, 10, 20, 0.5f))}), "f.json");
    ASSERT_TRUE(frame.ok()) << frame.status().ToString();
    EXPECT_EQ(frame->people[0].format, format) << points;
    EXPECT_EQ(frame->people[0].body.size(), 3u * points);
  }
  const std::string m =
      ErrorOf(ParseOpenPoseJson(DocumentJson({PersonJson(Triplets(20, 1, 1, 1))}), "f.json").status());
  EXPECT_EQ(m, "f.json person 0 pose_keypoints_2d: has 60 values, expected 75 (body25), 54 (coco18), "
               "51 (coco17), 171 (internal), 78 (halpe26), 399 (coco-wholebody) or 99 (mediapipe33)");
}

TEST(OpenPoseJsonTest, HandsMissingEmptyOrFull) {
  const std::vector<float> body = Triplets(25, 100, 200, 0.9f);
  const std::vector<float> hand = Triplets(21, 300, 400, 0.7f);
  const std::string doc = DocumentJson({
      PersonJson(body),
      PersonJson(body, ",\"hand_left_keypoints_2d\":[],\"hand_right_keypoints_2d\":[]"),
      PersonJson(body, ",\"hand_left_keypoints_2d\":[" + Join(hand) + "],\"hand_right_keypoints_2d\":[]"),
  });
  Result<KeypointFrame> frame = ParseOpenPoseJson(doc, "f.json");
  ASSERT_TRUE(frame.ok()) << frame.status().ToString();
  ASSERT_EQ(frame->people.size(), 3u);
  EXPECT_TRUE(frame->people[0].left_hand.empty());
  EXPECT_TRUE(frame->people[1].left_hand.empty());
  EXPECT_TRUE(frame->people[1].right_hand.empty());
  EXPECT_EQ(frame->people[2].left_hand, hand);
  EXPECT_TRUE(frame->people[2].right_hand.empty());

  const std::string bad = DocumentJson({PersonJson(body), PersonJson(body, ",\"hand_right_keypoints_2d\":[" +
                                                                                Join(Triplets(20, 1, 1, 1)) + "]")});
  EXPECT_EQ(ErrorOf(ParseOpenPoseJson(bad, "clip.json").status()),
            "clip.json person 1 hand_right_keypoints_2d: has 60 values, expected 0 or 63 (21 hand points x 3)");
}

TEST(OpenPoseJsonTest, EmptyPeopleIsAFrameWithNoPerson) {
  TempDir dir;
  const std::string path = dir.Write("x_000000000003_keypoints.json", "{\"version\":1.3,\"people\":[]}");
  Result<KeypointFrame> frame = ReadOpenPoseJsonFile(path);
  ASSERT_TRUE(frame.ok()) << frame.status().ToString();
  EXPECT_EQ(frame->frame_number, 3);
  EXPECT_TRUE(frame->people.empty());
  EXPECT_EQ(SelectMainPerson(*frame), -1);
}

TEST(OpenPoseJsonTest, MalformedJsonNamesTheFileAndByte) {
  const std::string m = ErrorOf(ParseOpenPoseJson("{\"people\": [1, 2", "broken.json").status());
  EXPECT_TRUE(Contains(m, "broken.json: malformed JSON at byte 17: parse error at line 1, column 17")) << m;
  EXPECT_TRUE(Contains(ErrorOf(ParseOpenPoseJson("", "empty.json").status()), "empty.json: malformed JSON"));
  EXPECT_TRUE(Contains(ErrorOf(ParseOpenPoseJson("{\"people\":[]} x", "tail.json").status()), "malformed JSON"));
}

TEST(OpenPoseJsonTest, ValidatesEveryType) {
  const std::string body = Join(Triplets(25, 1, 1, 0.5f));
  struct Case {
    std::string doc;
    std::string error;
  } cases[] = {
      {"[1,2]", "f.json: top level is an array, expected an object"},
      {"{\"version\":1.3}", "f.json: no \"people\" array"},
      {"{\"people\":{}}", "f.json: \"people\" is an object, expected an array"},
      {"{\"people\":[7]}", "f.json person 0: is a number, expected an object"},
      {"{\"people\":[{}]}", "f.json person 0: no \"pose_keypoints_2d\" array"},
      {"{\"people\":[{\"pose_keypoints_2d\":\"1,2\"}]}", "f.json person 0 pose_keypoints_2d: is a string"},
      {"{\"people\":[{\"pose_keypoints_2d\":[1,2,\"3\"]}]}",
       "f.json person 0 pose_keypoints_2d[2] is a string, expected a number"},
      {"{\"people\":[{\"pose_keypoints_2d\":[1,null,0]}]}", "f.json person 0 pose_keypoints_2d[1] is a null"},
      {"{\"people\":[{\"pose_keypoints_2d\":[1,2,true]}]}", "pose_keypoints_2d[2] is a boolean"},
      {"{\"people\":[{\"pose_keypoints_2d\":[1,2,[0]]}]}", "pose_keypoints_2d[2] is an array"},
      {"{\"people\":[{\"pose_keypoints_2d\":[1e300,2,0]}]}", "pose_keypoints_2d[0] 1e+300 does not fit a float"},
      {"{\"people\":[{\"pose_keypoints_2d\":[1,2,1.5]}]}", "pose_keypoints_2d[2] is a confidence of 1.5, expected [0, 1]"},
      {"{\"people\":[{\"pose_keypoints_2d\":[" + body + "],\"hand_left_keypoints_2d\":null}]}",
       "f.json person 0 hand_left_keypoints_2d: is a null, expected an array"},
      {"{\"people\":[{\"pose_keypoints_2d\":[" + Join(Triplets(57, 1, 1, 1)) + "],\"hand_left_keypoints_2d\":[" +
           Join(Triplets(21, 1, 1, 1)) + "]}]}",
       "hand_left_keypoints_2d: must be empty when pose_keypoints_2d holds the internal points"},
  };
  for (const Case& c : cases) {
    const std::string m = ErrorOf(ParseOpenPoseJson(c.doc, "f.json").status());
    EXPECT_TRUE(Contains(m, c.error)) << c.doc << "\n  got: " << m << "\n  want: " << c.error;
  }
}

TEST(OpenPoseJsonTest, MissingFileIsNotFound) {
  TempDir dir;
  Result<KeypointFrame> frame = ReadOpenPoseJsonFile(dir.path() + "/nope_keypoints.json");
  ASSERT_FALSE(frame.ok());
  EXPECT_EQ(frame.status().code(), Status::Code::kNotFound);
  EXPECT_TRUE(Contains(frame.status().message(), "nope_keypoints.json"));
}

TEST(OpenPoseDirectoryTest, OrdersByFrameNumberNumerically) {
  TempDir dir;
  // Lexicographic order would be 000000000002, 10, 1.
  dir.Write("video_000000000002_keypoints.json", SinglePersonDoc(2));
  dir.Write("video_10_keypoints.json", SinglePersonDoc(10));
  dir.Write("video_1_keypoints.json", SinglePersonDoc(1));
  dir.Write("notes.txt", "not json");
  dir.Write("video_3.json", "not json either");
  fs::create_directory(fs::path(dir.path()) / "sub_4_keypoints.json");  // a directory: skipped
  Result<std::vector<KeypointFrame>> frames = ReadOpenPoseDirectory(dir.path());
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  ASSERT_EQ(frames->size(), 3u);
  const int expected[] = {1, 2, 10};
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ((*frames)[i].frame_number, expected[i]);
    ASSERT_EQ((*frames)[i].people.size(), 1u);
    EXPECT_EQ((*frames)[i].people[0].body[0], static_cast<float>(expected[i])) << "file content matches its name";
  }
}

TEST(OpenPoseDirectoryTest, DuplicateFrameNumbersNameBothFiles) {
  TempDir dir;
  dir.Write("a_1_keypoints.json", SinglePersonDoc(1));
  dir.Write("b_000000000001_keypoints.json", SinglePersonDoc(1));
  const std::string m = ErrorOf(ReadOpenPoseDirectory(dir.path()).status());
  EXPECT_TRUE(Contains(m, "a_1_keypoints.json and b_000000000001_keypoints.json both hold frame 1")) << m;
  EXPECT_TRUE(Contains(m, dir.path())) << m;
}

TEST(OpenPoseDirectoryTest, NoMatchingFileNamesTheDirectory) {
  TempDir dir;
  dir.Write("readme.txt", "x");
  Result<std::vector<KeypointFrame>> frames = ReadOpenPoseDirectory(dir.path());
  const std::string m = ErrorOf(frames.status());
  EXPECT_TRUE(Contains(m, dir.path() + ": no OpenPose files (*_keypoints.json)")) << m;
  EXPECT_FALSE(ReadOpenPoseDirectory(dir.path() + "/missing").ok());
}

TEST(OpenPoseDirectoryTest, ErrorsNameTheFile) {
  TempDir dir;
  dir.Write("v_000000000000_keypoints.json", SinglePersonDoc(0));
  dir.Write("v_000000000001_keypoints.json", "{\"people\":[");
  std::string m = ErrorOf(ReadOpenPoseDirectory(dir.path()).status());
  EXPECT_TRUE(Contains(m, "v_000000000001_keypoints.json: malformed JSON")) << m;

  TempDir other;
  other.Write("summary_keypoints.json", SinglePersonDoc(0));
  m = ErrorOf(ReadOpenPoseDirectory(other.path()).status());
  EXPECT_TRUE(Contains(m, "summary_keypoints.json has no frame number")) << m;
}

TEST(OpenPoseJsonTest, PersonIdIsTheDetectorIdentity) {
  const std::vector<float> body = Triplets(25, 10, 20, 0.9f);
  auto id_of = [&](const std::string& person_id) {
    const std::string person = "{\"person_id\":" + person_id + ",\"pose_keypoints_2d\":[" + Join(body) + "]}";
    Result<KeypointFrame> frame = ParseOpenPoseJson(DocumentJson({person}), "id.json");
    return frame.ok() ? frame->people[0].detector_id : -100;
  };
  EXPECT_EQ(id_of("[4]"), 4);
  EXPECT_EQ(id_of("7"), 7);
  EXPECT_EQ(id_of("[-1]"), -1) << "OpenPose without tracking";
  EXPECT_EQ(id_of("[]"), -1);
  Result<KeypointFrame> none = ParseOpenPoseJson(DocumentJson({PersonJson(body)}), "id.json");
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->people[0].detector_id, -1);
  for (const char* bad : {"[\"a\"]", "[1.5]", "[-2]", "[1,2]", "{}", "[4294967296]"}) {
    const std::string person = "{\"person_id\":" + std::string(bad) + ",\"pose_keypoints_2d\":[" + Join(body) + "]}";
    Result<KeypointFrame> frame = ParseOpenPoseJson(DocumentJson({person}), "id.json");
    ASSERT_FALSE(frame.ok()) << bad;
    EXPECT_NE(frame.status().message().find("id.json person 0 person_id"), std::string::npos) << frame.status().message();
  }
}

TEST(FormatOpenPoseJsonTest, WritesTheDetectorIdentity) {
  DetectedPerson person;
  person.body = Triplets(25, 1, 2, 1);
  person.detector_id = 12;
  Result<KeypointFrame> back = ParseOpenPoseJson(FormatOpenPoseJson({person}), "w.json");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->people[0].detector_id, 12);
}

TEST(FormatOpenPoseJsonTest, HasTheOpenPoseLayout) {
  DetectedPerson p;
  p.body = Triplets(25, 1, 2, 1);
  const std::string text = FormatOpenPoseJson({p});
  EXPECT_TRUE(text.starts_with("{\"version\":1.3,\"people\":[{\"person_id\":[-1],\"pose_keypoints_2d\":[1,2,1,2,3,1,"))
      << text;
  EXPECT_TRUE(Contains(text, "],\"face_keypoints_2d\":[],\"hand_left_keypoints_2d\":[],\"hand_right_keypoints_2d\":[],"
                             "\"pose_keypoints_3d\":[],\"face_keypoints_3d\":[],\"hand_left_keypoints_3d\":[],"
                             "\"hand_right_keypoints_3d\":[]}]}"))
      << text;
  const nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  ASSERT_FALSE(doc.is_discarded());
  EXPECT_EQ(doc["version"].get<double>(), 1.3);
  EXPECT_EQ(FormatOpenPoseJson({}), "{\"version\":1.3,\"people\":[]}");
}

TEST(FormatOpenPoseJsonTest, RoundTripsThroughTheParser) {
  std::vector<DetectedPerson> people(3);
  people[0].body = Triplets(25, 960.123456f, 0.1f, 0.3f);
  people[0].left_hand = Triplets(21, 1.0f / 3.0f, 1e-7f, 1.0f);
  people[0].right_hand = Triplets(21, 1234.5678f, -5.25f, 0.0f);
  people[1].format = KeypointFormat::kCoco17;
  people[1].body = Triplets(17, 3, 4, 0.999999f);
  people[2].format = KeypointFormat::kInternal;
  people[2].body = Triplets(57, 7, 8, 0.5f);
  Result<KeypointFrame> frame = ParseOpenPoseJson(FormatOpenPoseJson(people), "written.json");
  ASSERT_TRUE(frame.ok()) << frame.status().ToString();
  ASSERT_EQ(frame->people.size(), 3u);
  for (size_t k = 0; k < people.size(); ++k) {
    EXPECT_EQ(frame->people[k].format, people[k].format) << k;
    EXPECT_EQ(frame->people[k].body, people[k].body) << k << ": floats are written exactly";
    EXPECT_EQ(frame->people[k].left_hand, people[k].left_hand) << k;
    EXPECT_EQ(frame->people[k].right_hand, people[k].right_hand) << k;
  }
}

TEST(FormatOpenPoseJsonTest, InternalPointsRoundTripThroughAFile) {
  Keypoints2D k;
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    if (p % 3 != 0) k.Set(p, 0.01f * p - 0.2f, 0.3f - 0.005f * p);
  }
  const Camera portrait = Camera::ForFrame(608, 1080);
  TempDir dir;
  const std::string path = dir.Write("out_000000000009_keypoints.json", FormatOpenPoseJson({ToBody25(k, portrait)}));
  Result<std::vector<KeypointFrame>> frames = ReadFrames(path, 608, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  ASSERT_EQ((*frames)[0].people.size(), 1u);
  Result<Keypoints2D> back = ToInternal((*frames)[0].people[0], portrait);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  for (int i = 0; i < keypoints::kInputSize; ++i) EXPECT_NEAR(back->xyv[i], k.xyv[i], kTolerance) << i;
}

}  // namespace
}  // namespace mocapnet
