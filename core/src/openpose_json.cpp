#include "mocapnet/openpose_json.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <exception>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <system_error>
#include <utility>

#include "keypoint_read.h"
#include "mocapnet/keypoint_json.h"
#include "mocapnet/openpose_names.h"

namespace mocapnet {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

Result<KeypointFrame> ParseOpenPoseJsonUnguarded(std::string_view text, const std::string& source) {
  const OpenPoseFrameName name = OpenPoseFrameNumber(keypoint_read::FileName(source));
  if (!name.fits) return Status::InvalidArgument(source + ": frame number in the file name does not fit an int");
  Result<json> doc = ParseJson(text, source);
  if (!doc.ok()) return doc.status();
  Result<KeypointFrame> frame = FrameFromOpenPoseJson(*doc, source);
  if (frame.ok()) frame->frame_number = name.number;
  return frame;
}

// Appends the shortest decimal form that reads back as the same float.
void AppendFloat(float value, std::string* out) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out->append(buffer, result.ptr);
}

// JSON has no NaN or infinity: such a triplet is written as not found.
void AppendTriplets(const std::vector<float>& values, std::string* out) {
  out->push_back('[');
  for (size_t k = 0; k < values.size(); ++k) {
    if (k > 0) out->push_back(',');
    const size_t first = k - k % 3;
    const size_t last = std::min(first + 3, values.size());
    const bool finite = std::all_of(values.begin() + first, values.begin() + last,
                                    [](float v) { return std::isfinite(v); });
    AppendFloat(finite ? values[k] : 0.0f, out);
  }
  out->push_back(']');
}

}  // namespace

Result<KeypointFrame> ParseOpenPoseJson(std::string_view text, const std::string& source) {
  // nlohmann::json is used without exceptions, but allocation or a library
  // corner case may still throw; nothing escapes the API.
  try {
    return ParseOpenPoseJsonUnguarded(text, source);
  } catch (const std::exception& e) {
    return Status::Internal(source + ": unexpected failure while reading OpenPose JSON: " + e.what());
  }
}

Result<KeypointFrame> ReadOpenPoseJsonFile(const std::string& path) {
  Result<std::string> text = keypoint_read::ReadInputFile(path);
  if (!text.ok()) return text.status();
  return ParseOpenPoseJson(*text, path);
}

Result<std::vector<KeypointFrame>> ReadOpenPoseDirectory(const std::string& directory) {
  std::error_code ec;
  if (!fs::is_directory(directory, ec)) return Status::NotFound(directory + ": no such directory");
  struct Entry {
    int frame;
    std::string name;
  };
  std::vector<Entry> entries;
  fs::directory_iterator it(directory, ec);
  if (ec) return Status::IoError(directory + ": cannot list the directory: " + ec.message());
  for (; it != fs::directory_iterator(); it.increment(ec)) {
    if (ec) return Status::IoError(directory + ": cannot list the directory: " + ec.message());
    const std::string name = it->path().filename().string();
    if (!IsOpenPoseKeypointsFileName(name) || !it->is_regular_file(ec)) continue;
    const OpenPoseFrameName frame = OpenPoseFrameNumber(name);
    if (!frame.has_number || !frame.fits) {
      return Status::InvalidArgument(directory + ": " + name +
                                     " has no frame number (expected <name>_<digits>_keypoints.json, "
                                     "with at most 2147483647)");
    }
    entries.push_back({frame.number, name});
  }
  if (ec) return Status::IoError(directory + ": cannot list the directory: " + ec.message());
  if (entries.empty()) {
    return Status::NotFound(directory + ": no OpenPose files (*_keypoints.json) in the directory");
  }
  // Numeric order: "..._10_keypoints.json" comes after "..._2_keypoints.json"
  // whatever the zero padding.
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return a.frame != b.frame ? a.frame < b.frame : a.name < b.name;
  });
  for (size_t i = 1; i < entries.size(); ++i) {
    if (entries[i].frame == entries[i - 1].frame) {
      return Status::InvalidArgument(directory + ": " + entries[i - 1].name + " and " + entries[i].name +
                                     " both hold frame " + std::to_string(entries[i].frame));
    }
  }
  std::vector<KeypointFrame> frames;
  frames.reserve(entries.size());
  for (const Entry& entry : entries) {
    Result<KeypointFrame> frame = ReadOpenPoseJsonFile((fs::path(directory) / entry.name).string());
    if (!frame.ok()) return frame.status();
    frames.push_back(std::move(frame).value());
    frames.back().frame_number = entry.frame;
  }
  return frames;
}

std::string FormatOpenPoseJson(const std::vector<DetectedPerson>& people) {
  std::string out = "{\"version\":1.3,\"people\":[";
  for (size_t k = 0; k < people.size(); ++k) {
    if (k > 0) out.push_back(',');
    out += "{\"person_id\":[" + std::to_string(people[k].detector_id) + "],\"pose_keypoints_2d\":";
    AppendTriplets(people[k].body, &out);
    out += ",\"face_keypoints_2d\":[],\"hand_left_keypoints_2d\":";
    AppendTriplets(people[k].left_hand, &out);
    out += ",\"hand_right_keypoints_2d\":";
    AppendTriplets(people[k].right_hand, &out);
    out += ",\"pose_keypoints_3d\":[],\"face_keypoints_3d\":[],\"hand_left_keypoints_3d\":[],"
           "\"hand_right_keypoints_3d\":[]}";
  }
  out += "]}";
  return out;
}

}  // namespace mocapnet
