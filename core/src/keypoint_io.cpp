#include "mocapnet/keypoint_io.h"

#include <cmath>
#include <exception>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <system_error>
#include <utility>

#include "keypoint_read.h"
#include "mocapnet/keypoint_csv.h"
#include "mocapnet/keypoint_json.h"
#include "mocapnet/mmpose_json.h"
#include "mocapnet/openpose_json.h"

namespace mocapnet {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

Status CheckFrameSize(const ReadOptions& options, const std::string& source) {
  if (options.width <= 0 || options.height <= 0) {
    return Status::InvalidArgument(source + ": frame size must be positive to scale normalized coordinates, got " +
                                   std::to_string(options.width) + " x " + std::to_string(options.height));
  }
  return Status::Ok();
}


// One .json file: an OpenPose document (an object) or MMPose predictions (a list).
Result<std::vector<KeypointFrame>> ParseKeypointJsonUnguarded(std::string_view text, const std::string& source) {
  Result<json> doc = ParseJson(text, source);
  if (!doc.ok()) return doc.status();
  if (doc->is_array()) return FramesFromMmposeJson(*doc, source);
  Result<KeypointFrame> frame = ParseOpenPoseJson(text, source);
  if (!frame.ok()) return frame.status();
  return std::vector<KeypointFrame>{std::move(frame).value()};
}

}  // namespace

Coordinates ToPixels(const ReadOptions& options, std::vector<KeypointFrame>* frames) {
  std::vector<const DetectedPerson*> people;
  for (const KeypointFrame& f : *frames) {
    for (const DetectedPerson& p : f.people) people.push_back(&p);
  }
  const Coordinates used = ResolveCoordinates(options.coordinates, people);
  if (used == Coordinates::kNormalized) {
    for (KeypointFrame& f : *frames) {
      for (DetectedPerson& p : f.people) NormalizedToPixels(options.width, options.height, &p);
    }
  }
  return used;
}

namespace {

// Reads as written, then applies the coordinate rule to the whole input.
template <class Read>
Result<KeypointInput> ReadInPixels(const ReadOptions& options, const std::string& source, const Read& read) {
  MOCAPNET_RETURN_IF_ERROR(CheckFrameSize(options, source));
  try {
    Result<std::vector<KeypointFrame>> frames = read();
    if (!frames.ok()) return frames.status();
    KeypointInput input;
    input.frames = std::move(frames).value();
    input.coordinates = ToPixels(options, &input.frames);
    return input;
  } catch (const std::exception& e) {
    return Status::Internal(source + ": unexpected failure while reading: " + e.what());
  }
}

}  // namespace

Result<KeypointInput> ParseMocapNetCsv(std::string_view text, const std::string& source, const ReadOptions& options) {
  return ReadInPixels(options, source, [&] { return ParseMocapNetCsvAsWritten(text, source); });
}

Result<KeypointInput> ParseKeypointJson(std::string_view text, const std::string& source, const ReadOptions& options) {
  return ReadInPixels(options, source, [&] { return ParseKeypointJsonUnguarded(text, source); });
}

Result<KeypointInput> ReadKeypoints(const std::string& path, const ReadOptions& options) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) return Status::NotFound(path + ": no such file or directory");
  if (fs::is_directory(status)) return ReadInPixels(options, path, [&] { return ReadOpenPoseDirectory(path); });
  const std::string extension = keypoint_read::Lower(fs::path(path).extension().string());
  if (extension != ".json" && extension != ".csv") {
    return Status::InvalidArgument(path +
                                   ": unknown keypoint input, expected a directory of OpenPose files, "
                                   "a .json file (OpenPose or MMPose) or a .csv file (MocapNET)");
  }
  Result<std::string> text = keypoint_read::ReadInputFile(path);
  if (!text.ok()) return text.status();
  return extension == ".csv" ? ParseMocapNetCsv(*text, path, options) : ParseKeypointJson(*text, path, options);
}

int SelectMainPerson(const KeypointFrame& frame) {
  int best = -1;
  double best_score = -1;
  for (size_t k = 0; k < frame.people.size(); ++k) {
    const std::vector<float>& body = frame.people[k].body;
    double score = 0;
    for (size_t c = 2; c < body.size(); c += 3) {
      if (std::isfinite(body[c]) && body[c] >= keypoints::kDefaultConfidenceThreshold) score += body[c];
    }
    if (score > best_score) {  // strict: ties keep the first
      best = static_cast<int>(k);
      best_score = score;
    }
  }
  return best;
}

}  // namespace mocapnet
