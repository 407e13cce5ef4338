// OpenPose's JSON files: one frame's document, a file, a folder of per-frame
// files (openpose_names.h), and the writer. The forms of a person and of a
// document are keypoint_json.h's; keypoint_io.h reads every input format.
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "mocapnet/keypoint_io.h"
#include "mocapnet/status.h"

namespace mocapnet {

// One document; the frame number comes from `source`'s file name
// (OpenPoseFrameNumber), 0 without one.
Result<KeypointFrame> ParseOpenPoseJson(std::string_view text, const std::string& source);
Result<KeypointFrame> ReadOpenPoseJsonFile(const std::string& path);
// The folder's "*_keypoints.json" files, ordered by frame number (other
// files are ignored; none, or two files of one frame, is an error).
Result<std::vector<KeypointFrame>> ReadOpenPoseDirectory(const std::string& directory);

// One OpenPose JSON document (version 1.3) holding `people`; values that are
// not finite are written as a point not found (JSON has no NaN).
std::string FormatOpenPoseJson(const std::vector<DetectedPerson>& people);

}  // namespace mocapnet
