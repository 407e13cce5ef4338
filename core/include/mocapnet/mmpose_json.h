// MMPose inferencer predictions (.json whose top level is a list; the
// format is described in keypoint_io.h): a video's frames, or an image's
// instances as one frame.
//
// Thread safety: pure functions.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mocapnet/keypoint_io.h"
#include "mocapnet/status.h"

namespace mocapnet {

// The frames of a parsed predictions document (an array), coordinates as
// written; errors name `source`, the frame and the instance.
Result<std::vector<KeypointFrame>> FramesFromMmposeJson(const nlohmann::json& doc, const std::string& source);

}  // namespace mocapnet
