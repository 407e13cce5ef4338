// OpenPose's per-frame file names, "<name>_<frame>_keypoints.json" (OpenPose
// pads the frame to 12 digits): which names are keypoint files, their frame
// numbers, and the name of a frame's file as OpenPose writes it.
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <string_view>

namespace mocapnet {

inline constexpr std::string_view kOpenPoseKeypointsSuffix = "_keypoints.json";

// A name that ends in "_keypoints.json" (with something before it).
bool IsOpenPoseKeypointsFileName(std::string_view name);

struct OpenPoseFrameName {
  bool has_number = false;  // the name has digits before "_keypoints.json"
  bool fits = true;         // ... and they fit an int
  int number = 0;
};
// The frame number of "<name>_<digits>_keypoints.json": the last run of
// digits before "_keypoints", of any length (a run too long for an int is
// fits = false, never an overflow).
OpenPoseFrameName OpenPoseFrameNumber(std::string_view name);

// "<stem>_<frame as 12 digits>_keypoints.json"; frame >= 0.
std::string OpenPoseFileName(std::string_view stem, int frame);

}  // namespace mocapnet
