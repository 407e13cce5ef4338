#include "mocapnet/keypoint_io.h"
#include "mocapnet/keypoint_json.h"
#include "mocapnet/openpose_json.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

namespace mocapnet {
namespace {

namespace fs = std::filesystem;

constexpr float kTolerance = 1e-6f;
const Camera kCamera = Camera::ForFrame(1920, 1080);

// A fresh directory under the system temp dir, removed with its contents.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    const auto now = std::chrono::steady_clock::now().time_since_epoch().count();
    path_ = fs::temp_directory_path() / ("mocapnet_keypoint_io_test_" + std::to_string(::getpid()) + "_" +
                                         std::to_string(now) + "_" + std::to_string(counter++));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  std::string path() const { return path_.string(); }
  // Writes `text` to `name` inside the directory; returns the full path.
  std::string Write(const std::string& name, const std::string& text) const {
    const fs::path file = path_ / name;
    std::ofstream out(file, std::ios::binary);
    out << text;
    EXPECT_TRUE(out.good()) << file;
    return file.string();
  }

 private:
  fs::path path_;
};

// The readers at a frame size with auto coordinates: the frames they give.
Result<std::vector<KeypointFrame>> Frames(Result<KeypointInput> input) {
  if (!input.ok()) return input.status();
  return std::move(input->frames);
}
Result<std::vector<KeypointFrame>> ParseCsv(std::string_view text, const std::string& source, int width, int height) {
  return Frames(ParseMocapNetCsv(text, source, {width, height}));
}
Result<std::vector<KeypointFrame>> ReadFrames(const std::string& path, int width, int height) {
  return Frames(ReadKeypoints(path, {width, height}));
}

std::string Join(const std::vector<float>& values) {
  std::string out;
  for (size_t i = 0; i < values.size(); ++i) {
    if (i > 0) out += ",";
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.9g", static_cast<double>(values[i]));
    out += buffer;
  }
  return out;
}

std::vector<float> Triplets(int points, float x, float y, float c) {
  std::vector<float> v;
  for (int i = 0; i < points; ++i) v.insert(v.end(), {x + i, y + i, c});
  return v;
}

// One OpenPose person object, with hand arrays only when given.
std::string PersonJson(const std::vector<float>& body, const std::string& hands = "") {
  return "{\"person_id\":[-1],\"pose_keypoints_2d\":[" + Join(body) + "]" + hands + "}";
}

std::string DocumentJson(const std::vector<std::string>& people) {
  std::string out = "{\"version\":1.3,\"people\":[";
  for (size_t i = 0; i < people.size(); ++i) out += (i > 0 ? "," : "") + people[i];
  return out + "]}";
}

std::string ErrorOf(const Status& status) {
  EXPECT_FALSE(status.ok());
  EXPECT_EQ(status.message().find('\n'), std::string::npos) << "one line: " << status.message();
  return status.message();
}

bool Contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// ---------------------------------------------------------------------------
// OpenPose JSON.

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

// ---------------------------------------------------------------------------
// OpenPose directories.

std::string SinglePersonDoc(float x) { return DocumentJson({PersonJson(Triplets(25, x, 0, 1))}); }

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

// ---------------------------------------------------------------------------
// MocapNET CSV.

// BODY25 order as MocapNET spells it (written out independently of the reader).
const char* const kBodyNames[25] = {
    "head", "neck", "rshoulder", "relbow", "rhand", "lshoulder", "lelbow", "lwrist", "hip",
    "rhip", "rknee", "rfoot", "lhip", "lknee", "lfoot", "endsite_eye.r", "endsite_eye.l",
    "rear", "lear", "endsite_toe1-2.l", "endsite_toe5-3.l", "lheel", "endsite_toe1-2.r",
    "endsite_toe5-3.r", "rheel"};
const char* const kLeftHandNames[21] = {
    "lhand", "lthumb", "finger1-2.l", "finger1-3.l", "endsite_finger1-3.l", "finger2-1.l", "finger2-2.l",
    "finger2-3.l", "endsite_finger2-3.l", "finger3-1.l", "finger3-2.l", "finger3-3.l", "endsite_finger3-3.l",
    "finger4-1.l", "finger4-2.l", "finger4-3.l", "endsite_finger4-3.l", "finger5-1.l", "finger5-2.l",
    "finger5-3.l", "endsite_finger5-3.l"};

// A CSV built column by column, so tests can drop and shuffle columns.
struct Column {
  std::string name;
  std::vector<std::string> values;  // one per row
};

std::string Num(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.9g", v);
  return buffer;
}

void AddTriplet(std::vector<Column>* columns, const std::string& name, const std::vector<double>& x,
                const std::vector<double>& y, const std::vector<double>& v) {
  Column cx{"2DX_" + name, {}}, cy{"2DY_" + name, {}}, cv{"visible_" + name, {}};
  for (size_t r = 0; r < x.size(); ++r) {
    cx.values.push_back(Num(x[r]));
    cy.values.push_back(Num(y[r]));
    cv.values.push_back(Num(v[r]));
  }
  columns->push_back(cx);
  columns->push_back(cy);
  columns->push_back(cv);
}

std::string Render(const std::vector<Column>& columns, const std::string& eol = "\n") {
  std::string out;
  for (size_t c = 0; c < columns.size(); ++c) out += (c > 0 ? "," : "") + columns[c].name;
  out += eol;
  const size_t rows = columns.empty() ? 0 : columns[0].values.size();
  for (size_t r = 0; r < rows; ++r) {
    for (size_t c = 0; c < columns.size(); ++c) out += (c > 0 ? "," : "") + columns[c].values[r];
    out += eol;
  }
  return out;
}

// `rows` frames of one skeleton; body point i of row r at
// (scale * (i + 1 + 100 r), scale * (i + 2)), visible unless i % 4 == 3.
std::vector<Column> BodyCsv(int rows, double scale) {
  std::vector<Column> columns = {{"frameNumber", {}}, {"skeletonID", {}}, {"totalSkeletons", {}}};
  for (int r = 0; r < rows; ++r) {
    columns[0].values.push_back(std::to_string(r));
    columns[1].values.push_back("0");
    columns[2].values.push_back("1");
  }
  for (int i = 0; i < 25; ++i) {
    std::vector<double> x, y, v;
    for (int r = 0; r < rows; ++r) {
      x.push_back(scale * (i + 1 + 100 * r));
      y.push_back(scale * (i + 2));
      v.push_back(i % 4 == 3 ? 0 : 1);
    }
    AddTriplet(&columns, kBodyNames[i], x, y, v);
  }
  columns.push_back({"2DX_bkg", std::vector<std::string>(rows, "0")});
  return columns;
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

// ---------------------------------------------------------------------------
// Dispatch, writer, person selection.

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

}  // namespace

// ---------------------------------------------------------------------------
// MocapNET 2 CSV (2D_X_<joint>, no frame columns, normalized).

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
  } expected[] = {{"hip", keypoints::kMidHip},       {"neck", keypoints::kNeck},     {"head", keypoints::kNose},
                  {"lefteye", keypoints::kLEye},     {"rhand", keypoints::kRWrist},  {"lhand", keypoints::kLWrist},
                  {"rfoot", keypoints::kRAnkle},     {"es_lfoot", keypoints::kLBigToe}, {"rhip", keypoints::kRHip}};
  for (const auto& e : expected) {
    const int j = JointColumn(joints, e.joint);
    EXPECT_NEAR(p.body[3 * e.point], (0.1 + 0.01 * j + 0.002) * 1000, 1e-3) << e.joint;
    EXPECT_NEAR(p.body[3 * e.point + 1], (0.2 + 0.01 * j) * 500, 1e-3) << e.joint;
    EXPECT_EQ(p.body[3 * e.point + 2], 1.0f) << e.joint;
  }
  EXPECT_EQ(p.body[3 * keypoints::kLKnee + 2], 0.0f) << "zeros: not detected";
  EXPECT_EQ(p.body[3 * keypoints::kREar + 2], 0.0f) << "no ear joint in the armature";
  for (int h = 0; h < 2 * keypoints::kHandPoints; ++h) {
    EXPECT_EQ(p.body[3 * (keypoints::kLeftHandFirst + h) + 2], 0.0f) << "no finger columns: no hands, wrists included";
  }
  Result<Keypoints2D> k = ToInternal(p, Camera::ForFrame(1000, 500));
  ASSERT_TRUE(k.ok()) << k.status().ToString();
  EXPECT_EQ(k->VisibleCount(), 18) << "19 mapped body joints, lknee missing";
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

// ---------------------------------------------------------------------------
// MMPose inferencer predictions and the JSON coordinate rule.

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

}  // namespace mocapnet
