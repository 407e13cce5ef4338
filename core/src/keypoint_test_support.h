// Fixtures shared by the keypoint reader tests (keypoint_json_test.cpp,
// openpose_names_test.cpp, openpose_json_test.cpp, mmpose_json_test.cpp,
// keypoint_csv_test.cpp, keypoint_io_test.cpp): a scratch directory, the
// readers' frames, OpenPose documents and MocapNET CSVs written as text,
// one-line errors.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "mocapnet/camera.h"
#include "mocapnet/keypoint_io.h"
#include "mocapnet/status.h"

namespace mocapnet::testing_keypoints {

namespace fs = std::filesystem;

inline constexpr float kTolerance = 1e-6f;
inline const Camera kCamera = Camera::ForFrame(1920, 1080);

// A fresh directory under the system temp dir, removed with its contents.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    const auto now = std::chrono::steady_clock::now().time_since_epoch().count();
    path_ = fs::temp_directory_path() / ("mocapnet_keypoint_test_" + std::to_string(::getpid()) + "_" +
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
inline Result<std::vector<KeypointFrame>> Frames(Result<KeypointInput> input) {
  if (!input.ok()) return input.status();
  return std::move(input->frames);
}
inline Result<std::vector<KeypointFrame>> ReadFrames(const std::string& path, int width, int height) {
  return Frames(ReadKeypoints(path, {width, height}));
}

inline std::string Join(const std::vector<float>& values) {
  std::string out;
  for (size_t i = 0; i < values.size(); ++i) {
    if (i > 0) out += ",";
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.9g", static_cast<double>(values[i]));
    out += buffer;
  }
  return out;
}

inline std::vector<float> Triplets(int points, float x, float y, float c) {
  std::vector<float> v;
  for (int i = 0; i < points; ++i) v.insert(v.end(), {x + i, y + i, c});
  return v;
}

// One OpenPose person object, with hand arrays only when given.
inline std::string PersonJson(const std::vector<float>& body, const std::string& hands = "") {
  return "{\"person_id\":[-1],\"pose_keypoints_2d\":[" + Join(body) + "]" + hands + "}";
}

inline std::string DocumentJson(const std::vector<std::string>& people) {
  std::string out = "{\"version\":1.3,\"people\":[";
  for (size_t i = 0; i < people.size(); ++i) out += (i > 0 ? "," : "") + people[i];
  return out + "]}";
}

inline std::string ErrorOf(const Status& status) {
  EXPECT_FALSE(status.ok());
  EXPECT_EQ(status.message().find('\n'), std::string::npos) << "one line: " << status.message();
  return status.message();
}

inline bool Contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

inline std::string SinglePersonDoc(float x) { return DocumentJson({PersonJson(Triplets(25, x, 0, 1))}); }

// ---------------------------------------------------------------------------
// MocapNET CSV files.

// BODY25 order as MocapNET spells it (written out independently of the reader).
inline const char* const kBodyNames[25] = {
    "head", "neck", "rshoulder", "relbow", "rhand", "lshoulder", "lelbow", "lwrist", "hip",
    "rhip", "rknee", "rfoot", "lhip", "lknee", "lfoot", "endsite_eye.r", "endsite_eye.l",
    "rear", "lear", "endsite_toe1-2.l", "endsite_toe5-3.l", "lheel", "endsite_toe1-2.r",
    "endsite_toe5-3.r", "rheel"};
inline const char* const kLeftHandNames[21] = {
    "lhand", "lthumb", "finger1-2.l", "finger1-3.l", "endsite_finger1-3.l", "finger2-1.l", "finger2-2.l",
    "finger2-3.l", "endsite_finger2-3.l", "finger3-1.l", "finger3-2.l", "finger3-3.l", "endsite_finger3-3.l",
    "finger4-1.l", "finger4-2.l", "finger4-3.l", "endsite_finger4-3.l", "finger5-1.l", "finger5-2.l",
    "finger5-3.l", "endsite_finger5-3.l"};

// A CSV built column by column, so tests can drop and shuffle columns.
struct Column {
  std::string name;
  std::vector<std::string> values;  // one per row
};

inline std::string Num(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.9g", v);
  return buffer;
}

inline void AddTriplet(std::vector<Column>* columns, const std::string& name, const std::vector<double>& x,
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

inline std::string Render(const std::vector<Column>& columns, const std::string& eol = "\n") {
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
inline std::vector<Column> BodyCsv(int rows, double scale) {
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

}  // namespace mocapnet::testing_keypoints
