// Readers (and an OpenPose writer) for 2D keypoint files.
//
// Supported inputs:
//   * one OpenPose JSON file: {"people": [{"pose_keypoints_2d": [...],
//     "hand_left_keypoints_2d": [...], "hand_right_keypoints_2d": [...]}]};
//     the body format follows from the value count (75 -> BODY25,
//     54 -> COCO-18, 51 -> COCO-17, 171 -> internal); empty or missing hand
//     arrays mean no hands; an empty "people" list is a frame with no person.
//   * a directory of OpenPose per-frame files "<name>_<frame>_keypoints.json",
//     ordered by the frame number in their names (the last run of digits
//     before "_keypoints"); other files are ignored; no matching file is an
//     error.
//   * a MocapNET CSV file: a header row whose columns are found by name
//     (frameNumber, skeletonID, totalSkeletons optional, then
//     2DX_<name>,2DY_<name>,visible_<name> triplets for the BODY25 names as
//     MocapNET spells them and optionally its hand columns; other columns,
//     e.g. face or bkg, are ignored), then one row per frame (and skeleton).
//     Coordinates are taken as normalized to [0, 1] when every coordinate in
//     the file lies in [0, 1], and as pixels otherwise.
// Every error names the file, and the frame/row, person and field concerned.
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "mocapnet/keypoints.h"
#include "mocapnet/status.h"

namespace mocapnet {

struct KeypointFrame {
  int frame_number = 0;
  std::vector<DetectedPerson> people;  // may be empty: no person in this frame
};

Result<KeypointFrame> ParseOpenPoseJson(std::string_view text, const std::string& source);
Result<KeypointFrame> ReadOpenPoseJsonFile(const std::string& path);
Result<std::vector<KeypointFrame>> ReadOpenPoseDirectory(const std::string& directory);

// width and height convert normalized CSV coordinates to pixels.
Result<std::vector<KeypointFrame>> ParseMocapNetCsv(std::string_view text, const std::string& source,
                                                    int width, int height);
Result<std::vector<KeypointFrame>> ReadMocapNetCsvFile(const std::string& path, int width, int height);

// Dispatches on the path: a directory, a .json file or a .csv file.
Result<std::vector<KeypointFrame>> ReadKeypoints(const std::string& path, int width, int height);

// One OpenPose JSON document (version 1.3) holding `people`.
std::string FormatOpenPoseJson(const std::vector<DetectedPerson>& people);

// The person a single-person pipeline should follow: the one with the most
// confident visible body points (ties: the first). -1 if there is none.
int SelectMainPerson(const KeypointFrame& frame);

}  // namespace mocapnet
