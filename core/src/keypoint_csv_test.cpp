#include "mocapnet/keypoint_csv.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "keypoint_test_support.h"
#include "mocapnet/keypoint_io.h"

namespace mocapnet {
namespace {

using namespace testing_keypoints;

Result<std::vector<KeypointFrame>> ParseCsv(std::string_view text, const std::string& source, int width, int height) {
  return Frames(ParseMocapNetCsv(text, source, {width, height}));
}

// MocapNET's BVH armature joints, in the order its CSVs list them.
const std::vector<std::string> kMocapNet2Body = {
    "hip", "abdomen", "chest", "neck", "head", "lefteye", "es_lefteye", "righteye", "es_righteye",
    "rcollar", "rshoulder", "relbow", "rhand", "lcollar", "lshoulder", "lelbow", "lhand",
    "rbuttock", "rhip", "rknee", "rfoot", "es_rfoot", "lbuttock", "lhip", "lknee", "lfoot", "es_lfoot"};
std::vector<std::string> MocapNet2Fingers(char side) {
  std::vector<std::string> out;
  for (const char* finger : {"thumb", "index", "mid", "ring", "pinky"}) {
    const std::string f = std::string(1, side) + finger;
    for (const std::string& j : {f + "1", f + "2", "es_" + f + "2"}) out.push_back(j);
  }
  return out;
}

// Row r of joint j: x = 0.1 + 0.01 j + 0.001 r, y = 0.2 + 0.01 j; the
// values MocapNET writes for an undetected joint are zeros.
std::string MocapNet2Csv(const std::vector<std::string>& joints, int rows,
                         const std::vector<std::string>& missing = {}) {
  std::string out;
  for (size_t j = 0; j < joints.size(); ++j) {
    if (j > 0) out += ",";
    out += "2D_X_" + joints[j] + ",2D_Y_" + joints[j] + ",2D_vis_" + joints[j];
  }
  out += "\n";
  for (int r = 0; r < rows; ++r) {
    for (size_t j = 0; j < joints.size(); ++j) {
      const bool gone = std::find(missing.begin(), missing.end(), joints[j]) != missing.end();
      char cell[64];
      std::snprintf(cell, sizeof cell, "%s%g,%g,%g", j ? "," : "", gone ? 0.0 : 0.1 + 0.01 * j + 0.001 * r,
                    gone ? 0.0 : 0.2 + 0.01 * j, gone ? 0.0 : 1.0);
      out += cell;
    }
    out += "\n";
  }
  return out;
}

int JointColumn(const std::vector<std::string>& joints, const std::string& name) {
  return static_cast<int>(std::find(joints.begin(), joints.end(), name) - joints.begin());
}

TEST(MocapNetCsvTest, FindsColumnsByNameInAnyOrder) {
  std::vector<Column> columns = BodyCsv(3, 1.0);  // pixels: values well above 1
  std::mt19937 rng(1234);
  std::shuffle(columns.begin(), columns.end(), rng);
  ASSERT_NE(columns[0].name, "frameNumber") << "the shuffle must move something";
  Result<std::vector<KeypointFrame>> frames = ParseCsv(Render(columns), "clip.csv", 1920, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  ASSERT_EQ(frames->size(), 3u);
  for (int r = 0; r < 3; ++r) {
    const KeypointFrame& f = (*frames)[r];
    EXPECT_EQ(f.frame_number, r);
    ASSERT_EQ(f.people.size(), 1u);
    const DetectedPerson& p = f.people[0];
    EXPECT_EQ(p.format, KeypointFormat::kBody25);
    ASSERT_EQ(p.body.size(), 75u);
    EXPECT_TRUE(p.left_hand.empty());
    EXPECT_TRUE(p.right_hand.empty());
    for (int i = 0; i < 25; ++i) {
      EXPECT_FLOAT_EQ(p.body[3 * i], i + 1 + 100 * r) << kBodyNames[i];
      EXPECT_FLOAT_EQ(p.body[3 * i + 1], i + 2) << kBodyNames[i];
      EXPECT_FLOAT_EQ(p.body[3 * i + 2], i % 4 == 3 ? 0 : 1) << kBodyNames[i];
    }
  }
}

TEST(MocapNetCsvTest, NormalizedCoordinatesAreScaledToPixels) {
  std::vector<Column> columns = BodyCsv(2, 0.001);  // all in [0, 1]
  Result<std::vector<KeypointFrame>> frames = ParseCsv(Render(columns), "n.csv", 608, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  const DetectedPerson& p = (*frames)[1].people[0];
  // Point 2 (rshoulder) in row 1: (0.001 * 103, 0.001 * 4) normalized.
  EXPECT_NEAR(p.body[6], 0.103 * 608, 1e-3);
  EXPECT_NEAR(p.body[7], 0.004 * 1080, 1e-3);
  EXPECT_EQ(p.body[8], 1.0f);

  // A single coordinate outside [-1, 2] anywhere makes the whole file pixels.
  columns = BodyCsv(2, 0.001);
  for (Column& c : columns) {
    if (c.name == "2DY_rheel") c.values[1] = "2.5";
  }
  frames = ParseCsv(Render(columns), "p.csv", 608, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  EXPECT_FLOAT_EQ((*frames)[0].people[0].body[0], 0.001f);
  EXPECT_FLOAT_EQ((*frames)[1].people[0].body[3 * 24 + 1], 2.5f);
}

TEST(MocapNetCsvTest, OutOfFramePointsKeepAFileNormalized) {
  std::vector<Column> columns = BodyCsv(2, 0.01);
  for (Column& c : columns) {
    if (c.name == "2DX_lheel") c.values[0] = "-0.07";
    if (c.name == "2DY_rheel") c.values[1] = "1.03";
  }
  Result<KeypointInput> input = ParseMocapNetCsv(Render(columns), "feet.csv", {1920, 1080});
  ASSERT_TRUE(input.ok()) << input.status().ToString();
  EXPECT_EQ(input->coordinates, Coordinates::kNormalized);
  EXPECT_NEAR(input->frames[0].people[0].body[3 * keypoints::kLHeel], -0.07 * 1920, 1e-3);
  EXPECT_NEAR(input->frames[1].people[0].body[3 * keypoints::kRHeel + 1], 1.03 * 1080, 1e-3);
  EXPECT_NEAR(input->frames[0].people[0].body[3 * keypoints::kNeck], 0.02 * 1920, 1e-3) << "the rest scaled too";
}

TEST(MocapNetCsvTest, ExplicitCoordinatesOverrideTheRule) {
  const std::string text = "2DX_neck,2DY_neck,visible_neck\n0.5,0.25,1\n";
  Result<KeypointInput> pixels = ParseMocapNetCsv(text, "o.csv", {1920, 1080, Coordinates::kPixels});
  ASSERT_TRUE(pixels.ok()) << pixels.status().ToString();
  EXPECT_EQ(pixels->coordinates, Coordinates::kPixels);
  EXPECT_FLOAT_EQ(pixels->frames[0].people[0].body[3], 0.5f);
  const std::string big = "2DX_neck,2DY_neck,visible_neck\n500,250,1\n";
  Result<KeypointInput> normalized = ParseMocapNetCsv(big, "o.csv", {100, 10, Coordinates::kNormalized});
  ASSERT_TRUE(normalized.ok()) << normalized.status().ToString();
  EXPECT_EQ(normalized->coordinates, Coordinates::kNormalized);
  EXPECT_FLOAT_EQ(normalized->frames[0].people[0].body[3], 50000.0f);
  Result<KeypointInput> automatic = ParseMocapNetCsv(big, "o.csv", {1920, 1080});
  ASSERT_TRUE(automatic.ok()) << automatic.status().ToString();
  EXPECT_EQ(automatic->coordinates, Coordinates::kPixels);
}

TEST(MocapNetCsvTest, NormalizedFileMapsToTheCameraCentre) {
  std::vector<Column> columns = BodyCsv(1, 0.01);
  for (Column& c : columns) {
    if (c.name == "2DX_neck") c.values[0] = "0.5";
    if (c.name == "2DY_neck") c.values[0] = "0.5";
  }
  Result<std::vector<KeypointFrame>> frames = ParseCsv(Render(columns), "n.csv", 1920, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  Result<Keypoints2D> k = ToInternal((*frames)[0].people[0], kCamera);
  ASSERT_TRUE(k.ok()) << k.status().ToString();
  EXPECT_NEAR(k->u(keypoints::kNeck), 0.0f, kTolerance);
  EXPECT_NEAR(k->v(keypoints::kNeck), 0.0f, kTolerance);
}

TEST(MocapNetCsvTest, ReadsHandColumnsInOpenPoseOrder) {
  std::vector<Column> columns = BodyCsv(1, 1.0);
  for (int i = 0; i < 21; ++i) AddTriplet(&columns, kLeftHandNames[i], {500.0 + i}, {600.0 + i}, {0.5});
  // Face columns are ignored.
  AddTriplet(&columns, "head_rchin_0", {1}, {2}, {1});
  std::shuffle(columns.begin(), columns.end(), std::mt19937(7));
  Result<std::vector<KeypointFrame>> frames = ParseCsv(Render(columns), "h.csv", 1920, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  const DetectedPerson& p = (*frames)[0].people[0];
  ASSERT_EQ(p.left_hand.size(), 63u);
  EXPECT_TRUE(p.right_hand.empty());
  for (int i = 0; i < 21; ++i) {
    EXPECT_FLOAT_EQ(p.left_hand[3 * i], 500.0f + i) << kLeftHandNames[i];
    EXPECT_FLOAT_EQ(p.left_hand[3 * i + 1], 600.0f + i);
    EXPECT_FLOAT_EQ(p.left_hand[3 * i + 2], 0.5f);
  }
  Result<Keypoints2D> k = ToInternal(p, kCamera);
  ASSERT_TRUE(k.ok()) << k.status().ToString();
  EXPECT_NEAR(k->u(keypoints::kLeftHandFirst + 4), (505 - 960) / kCamera.fx, kTolerance) << "index1 <- MCP";
}

TEST(MocapNetCsvTest, PartialHandHasItsMissingPointsInvisible) {
  std::vector<Column> columns = BodyCsv(1, 1.0);
  AddTriplet(&columns, "rthumb", {10}, {20}, {1});
  AddTriplet(&columns, "endsite_finger5-3.r", {30}, {40}, {1});
  Result<std::vector<KeypointFrame>> frames = ParseCsv(Render(columns), "h.csv", 1920, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  const DetectedPerson& p = (*frames)[0].people[0];
  ASSERT_EQ(p.right_hand.size(), 63u);
  std::vector<float> expected(63, 0.0f);
  // The hand's wrist is the body's "rhand" column (body point 4: x 5, y 6).
  expected[0] = 5, expected[1] = 6, expected[2] = 1;
  expected[3] = 10, expected[4] = 20, expected[5] = 1;
  expected[60] = 30, expected[61] = 40, expected[62] = 1;
  EXPECT_EQ(p.right_hand, expected);
  EXPECT_TRUE(p.left_hand.empty());
}

TEST(MocapNetCsvTest, AcceptsMocapNetsLhandSpellingOfTheLeftWrist) {
  std::vector<Column> columns = BodyCsv(1, 1.0);
  for (Column& c : columns) {
    if (c.name.ends_with("_lwrist")) c.name.replace(c.name.size() - 6, 6, "lhand");
  }
  Result<std::vector<KeypointFrame>> frames = ParseCsv(Render(columns), "w.csv", 1920, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  const DetectedPerson& p = (*frames)[0].people[0];
  EXPECT_FLOAT_EQ(p.body[3 * 7], 8.0f);
  EXPECT_FLOAT_EQ(p.body[3 * 7 + 1], 9.0f);
  // "lhand" is also the left hand's wrist column; alone it makes no hand.
  EXPECT_TRUE(p.left_hand.empty());
}

TEST(MocapNetCsvTest, MissingBodyColumnMeansNeverVisible) {
  std::vector<Column> columns = BodyCsv(2, 1.0);
  std::erase_if(columns, [](const Column& c) { return c.name == "2DX_lelbow"; });
  Result<std::vector<KeypointFrame>> frames = ParseCsv(Render(columns), "m.csv", 1920, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  for (const KeypointFrame& f : *frames) {
    const std::vector<float>& b = f.people[0].body;
    EXPECT_EQ(b[3 * 6], 0.0f);
    EXPECT_EQ(b[3 * 6 + 1], 0.0f);
    EXPECT_EQ(b[3 * 6 + 2], 0.0f) << "visible_lelbow exists but the point has no x";
    EXPECT_EQ(b[3 * 5 + 2], 1.0f);
  }

  // No body columns at all is an error.
  std::vector<Column> none = {{"frameNumber", {"0"}}, {"2DX_bkg", {"1"}}};
  AddTriplet(&none, "head_rchin_0", {1}, {2}, {1});
  const std::string m = ErrorOf(ParseCsv(Render(none), "none.csv", 1920, 1080).status());
  EXPECT_TRUE(Contains(m, "none.csv line 1: no body columns")) << m;
}

TEST(MocapNetCsvTest, HeaderWhitespaceCaseCrlfBomAndTrailingComma) {
  std::string text =
      "\xEF\xBB\xBF frameNumber , skeletonID,2dx_head , 2DY_HEAD,Visible_Head,2DX_EndSite_eye.l,"
      "2DY_EndSite_eye.l,visible_EndSite_eye.l,\r\n"
      "5, 0, 100, 200, 1, 110, 190, 0.5,\r\n"
      "\r\n"
      "6,0,101,201,1,111,191,0.25\r\n";
  Result<std::vector<KeypointFrame>> frames = ParseCsv(text, "crlf.csv", 1920, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  ASSERT_EQ(frames->size(), 2u);
  EXPECT_EQ((*frames)[0].frame_number, 5);
  EXPECT_EQ((*frames)[1].frame_number, 6);
  const std::vector<float>& b = (*frames)[1].people[0].body;
  EXPECT_FLOAT_EQ(b[0], 101);
  EXPECT_FLOAT_EQ(b[1], 201);
  EXPECT_FLOAT_EQ(b[2], 1);
  EXPECT_FLOAT_EQ(b[3 * keypoints::kLEye], 111);
  EXPECT_FLOAT_EQ(b[3 * keypoints::kLEye + 2], 0.25f);
}

TEST(MocapNetCsvTest, SkeletonsShareAFrameAndFramesAreSorted) {
  const std::string text =
      "frameNumber,skeletonID,totalSkeletons,2DX_neck,2DY_neck,visible_neck\n"
      "7,1,2,300,30,1\n"
      "3,0,1,100,10,1\n"
      "7,0,2,200,20,1\n";
  Result<std::vector<KeypointFrame>> frames = ParseCsv(text, "s.csv", 1920, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  ASSERT_EQ(frames->size(), 2u);
  EXPECT_EQ((*frames)[0].frame_number, 3);
  ASSERT_EQ((*frames)[1].people.size(), 2u);
  EXPECT_EQ((*frames)[1].frame_number, 7);
  EXPECT_FLOAT_EQ((*frames)[1].people[0].body[3], 200) << "ordered by skeleton ID";
  EXPECT_FLOAT_EQ((*frames)[1].people[1].body[3], 300);
  EXPECT_EQ((*frames)[1].people[1].detector_id, 1) << "the skeleton ID is the detector's identity";

  const std::string duplicate =
      "frameNumber,skeletonID,2DX_neck,2DY_neck,visible_neck\n"
      "7,0,300,30,1\n"
      "7,0,200,20,1\n";
  EXPECT_EQ(ErrorOf(ParseCsv(duplicate, "d.csv", 1920, 1080).status()),
            "d.csv lines 2 and 3: both hold frame 7 skeleton 0, expected one row per frame and skeleton");
}

TEST(MocapNetCsvTest, MissingFrameNumberUsesTheRowIndex) {
  const std::string text = "2DX_neck,2DY_neck,visible_neck\n300,30,1\n310,31,1\n320,32,1\n";
  Result<std::vector<KeypointFrame>> frames = ParseCsv(text, "r.csv", 1920, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  ASSERT_EQ(frames->size(), 3u);
  for (int r = 0; r < 3; ++r) {
    EXPECT_EQ((*frames)[r].frame_number, r);
    EXPECT_FLOAT_EQ((*frames)[r].people[0].body[3], 300 + 10 * r);
  }
}

TEST(MocapNetCsvTest, MalformedRowsNameFileLineAndColumn) {
  const std::string header = "frameNumber,2DX_neck,2DY_neck,visible_neck,bkg\n";
  struct Case {
    std::string rows;
    std::string error;
  } cases[] = {
      {"0,1,2,1,x\n1,1,2\n", "bad.csv line 3: has 3 fields, expected 5 as in the header"},
      {"0,1,2,1,x\n1,1,2,1,x,9,9\n", "bad.csv line 3: has 7 fields, expected 5 as in the header"},
      {"0,1,abc,1,x\n", "bad.csv line 2 column 2DY_neck: \"abc\" is not a number"},
      {"0,1,2.5.1,1,x\n", "bad.csv line 2 column 2DY_neck: \"2.5.1\" is not a number"},
      {"0,nan,2,1,x\n", "bad.csv line 2 column 2DX_neck: \"nan\", expected a finite number"},
      {"0,1,-inf,1,x\n", "bad.csv line 2 column 2DY_neck: \"-inf\", expected a finite number"},
      {"0,,2,1,x\n", "bad.csv line 2 column 2DX_neck: is empty, expected a number"},
      {"0,1,2,3,x\n", "bad.csv line 2 column visible_neck: \"3\", expected a visibility in [0, 1]"},
      {"1.5,1,2,1,x\n", "bad.csv line 2 column frameNumber: \"1.5\", expected a non-negative integer"},
      {"-1,1,2,1,x\n", "bad.csv line 2 column frameNumber: \"-1\", expected a non-negative integer"},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(ErrorOf(ParseCsv(header + c.rows, "bad.csv", 1920, 1080).status()), c.error) << c.rows;
  }
  // Text in an ignored column is fine.
  EXPECT_TRUE(ParseCsv(header + "0,1,2,1,anything\n", "ok.csv", 1920, 1080).ok());
}

TEST(MocapNetCsvTest, RejectsANonPositiveFrameSize) {
  const std::string text = "2DX_neck,2DY_neck,visible_neck\n0.3,0.3,1\n";
  for (auto [w, h] : {std::pair{0, 1080}, std::pair{1920, -1}}) {
    const std::string m = ErrorOf(ParseCsv(text, "z.csv", w, h).status());
    EXPECT_TRUE(Contains(m, "z.csv: frame size must be positive")) << m;
  }
  EXPECT_TRUE(Contains(ErrorOf(ParseCsv("", "e.csv", 1920, 1080).status()), "e.csv: empty file"));
}

TEST(MocapNetCsvTest, ReadsAFile) {
  TempDir dir;
  const std::string path = dir.Write("clip.csv", Render(BodyCsv(4, 1.0)));
  Result<std::vector<KeypointFrame>> frames = ReadFrames(path, 1920, 1080);
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  EXPECT_EQ(frames->size(), 4u);
  const std::string m = ErrorOf(ReadFrames(dir.path() + "/absent.csv", 1920, 1080).status());
  EXPECT_TRUE(Contains(m, "absent.csv")) << m;
}

TEST(MocapNet2CsvTest, ReadsJointsByNameAsTheInternalFormat) {
  std::vector<std::string> joints = kMocapNet2Body;
  std::shuffle(joints.begin(), joints.end(), std::mt19937(3));
  Result<KeypointInput> input = ParseMocapNetCsv(MocapNet2Csv(joints, 3, {"lknee"}), "v2.csv", {1000, 500});
  ASSERT_TRUE(input.ok()) << input.status().ToString();
  EXPECT_EQ(input->coordinates, Coordinates::kNormalized);
  ASSERT_EQ(input->frames.size(), 3u) << "one frame per row, numbered by position";
  EXPECT_EQ(input->frames[2].frame_number, 2);
  const DetectedPerson& p = input->frames[2].people[0];
  EXPECT_EQ(p.format, KeypointFormat::kInternal);
  ASSERT_EQ(p.body.size(), 171u);
  const struct {
    const char* joint;
    int point;
  } expected[] = {{"hip", keypoints::kMidHip},       {"neck", keypoints::kNeck},
                  {"lefteye", keypoints::kLEye},     {"rhand", keypoints::kRWrist},  {"lhand", keypoints::kLWrist},
                  {"rfoot", keypoints::kRAnkle},     {"es_lfoot", keypoints::kLBigToe}, {"rhip", keypoints::kRHip}};
  for (const auto& e : expected) {
    const int j = JointColumn(joints, e.joint);
    EXPECT_NEAR(p.body[3 * e.point], (0.1 + 0.01 * j + 0.002) * 1000, 1e-3) << e.joint;
    EXPECT_NEAR(p.body[3 * e.point + 1], (0.2 + 0.01 * j) * 500, 1e-3) << e.joint;
    EXPECT_EQ(p.body[3 * e.point + 2], 1.0f) << e.joint;
  }
  EXPECT_EQ(p.body[3 * keypoints::kLKnee + 2], 0.0f) << "zeros: not detected";
  EXPECT_EQ(p.body[3 * keypoints::kNose + 2], 0.0f) << "both eyes seen: head is their (or the ears') midpoint";
  EXPECT_EQ(p.body[3 * keypoints::kREar + 2], 0.0f) << "no ear joint in the armature";
  for (int h = 0; h < 2 * keypoints::kHandPoints; ++h) {
    EXPECT_EQ(p.body[3 * (keypoints::kLeftHandFirst + h) + 2], 0.0f) << "no finger columns: no hands, wrists included";
  }
  Result<Keypoints2D> k = ToInternal(p, Camera::ForFrame(1000, 500));
  ASSERT_TRUE(k.ok()) << k.status().ToString();
  EXPECT_EQ(k->VisibleCount(), 17) << "19 mapped body joints, lknee missing, head not the nose";
}

TEST(MocapNet2CsvTest, HeadIsTheNoseOnlyWhenAnEyeIsMissing) {
  // MocapNET's OpenPose converter writes the eyes' midpoint into "head" when it saw both eyes, else the nose.
  Result<KeypointInput> input = ParseMocapNetCsv(MocapNet2Csv(kMocapNet2Body, 1, {"righteye"}), "eye.csv", {1000, 500});
  ASSERT_TRUE(input.ok()) << input.status().ToString();
  const DetectedPerson& p = input->frames[0].people[0];
  EXPECT_NEAR(p.body[3 * keypoints::kNose], (0.1 + 0.01 * JointColumn(kMocapNet2Body, "head")) * 1000, 1e-3);
  EXPECT_EQ(p.body[3 * keypoints::kNose + 2], 1.0f);
  EXPECT_EQ(p.body[3 * keypoints::kREye + 2], 0.0f);
}

TEST(MocapNet2CsvTest, AFootEndSiteOnTheAnkleIsNotABigToe) {
  // MocapNET's OpenPose converter writes each ankle twice, into "rfoot" and "es_rfoot".
  std::string text = "2D_X_rfoot,2D_Y_rfoot,2D_vis_rfoot,2D_X_es_rfoot,2D_Y_es_rfoot,2D_vis_es_rfoot,"
                     "2D_X_lfoot,2D_Y_lfoot,2D_vis_lfoot,2D_X_es_lfoot,2D_Y_es_lfoot,2D_vis_es_lfoot\n"
                     "0.4,0.9,1,0.4,0.9,1,0.6,0.9,1,0.62,0.95,1\n";
  Result<KeypointInput> input = ParseMocapNetCsv(text, "feet.csv", {1000, 1000});
  ASSERT_TRUE(input.ok()) << input.status().ToString();
  const DetectedPerson& p = input->frames[0].people[0];
  EXPECT_EQ(p.body[3 * keypoints::kRAnkle + 2], 1.0f);
  EXPECT_EQ(p.body[3 * keypoints::kRBigToe + 2], 0.0f) << "the right end site is the ankle copied";
  EXPECT_NEAR(p.body[3 * keypoints::kLBigToe], 620, 1e-3) << "the left one is a toe of its own";
  EXPECT_EQ(p.body[3 * keypoints::kLBigToe + 2], 1.0f);
}

TEST(MocapNet2CsvTest, HandsAreOptionalPerSide) {
  std::vector<std::string> joints = kMocapNet2Body;
  const std::vector<std::string> right = MocapNet2Fingers('r');
  joints.insert(joints.end(), right.begin(), right.end());
  Result<KeypointInput> input = ParseMocapNetCsv(MocapNet2Csv(joints, 1), "hands.csv", {1000, 1000});
  ASSERT_TRUE(input.ok()) << input.status().ToString();
  const DetectedPerson& p = input->frames[0].people[0];
  const int first = keypoints::kRightHandFirst;
  EXPECT_NEAR(p.body[3 * first], (0.1 + 0.01 * JointColumn(joints, "rhand")) * 1000, 1e-3) << "wrist <- rhand";
  EXPECT_NEAR(p.body[3 * (first + 3)], (0.1 + 0.01 * JointColumn(joints, "es_rthumb2")) * 1000, 1e-3)
      << "thumb end <- es_rthumb2";
  EXPECT_NEAR(p.body[3 * (first + 13)], (0.1 + 0.01 * JointColumn(joints, "rpinky1")) * 1000, 1e-3)
      << "pinky1 <- rpinky1";
  for (int h = 0; h < keypoints::kHandPoints; ++h) {
    EXPECT_EQ(p.body[3 * (first + h) + 2], 1.0f) << h;
    EXPECT_EQ(p.body[3 * (keypoints::kLeftHandFirst + h) + 2], 0.0f) << h;
  }
}

TEST(MocapNet2CsvTest, HeaderWithoutKnownJointsIsRefused) {
  const std::string m = ErrorOf(ParseCsv("2D_X_abdomen,2D_Y_abdomen,2D_vis_abdomen\n0.5,0.5,1\n", "a.csv", 100, 100).status());
  EXPECT_EQ(m, "a.csv line 1: no body columns in the header (expected 2D_X_<joint>,2D_Y_<joint>,2D_vis_<joint> "
               "triplets such as 2D_X_hip,2D_Y_hip,2D_vis_hip)");
  const std::string bad = ErrorOf(ParseCsv("2D_X_hip,2D_Y_hip,2D_vis_hip\n0.5,x,1\n", "b.csv", 100, 100).status());
  EXPECT_EQ(bad, "b.csv line 2 column 2D_Y_hip: \"x\" is not a number");
}

}  // namespace
}  // namespace mocapnet
