// JSON forms of 2D keypoints, for readers of JSON that arrives from outside
// (OpenPose files, service requests).
//
// A person is an object holding a body array of (x, y, confidence)
// triplets in pixels and optional hand arrays (21 OpenPose hand points each;
// empty or missing means no hand). The body format follows from the value
// count: 75 BODY25, 54 COCO-18, 51 COCO-17, 171 internal (keypoints.h).
// Confidences must lie in [0, 1] and every value must be a finite number
// that fits a float. Errors name `where` and the field and index
// ("request frames[2] body[7] is a string, expected a number").
//
// Thread safety: pure functions.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "mocapnet/keypoint_io.h"
#include "mocapnet/status.h"

namespace mocapnet {

// The names of a person's arrays.
struct PersonFields {
  const char* body;
  const char* left_hand;
  const char* right_hand;
};
inline constexpr PersonFields kOpenPoseFields{"pose_keypoints_2d", "hand_left_keypoints_2d", "hand_right_keypoints_2d"};

// Parses JSON text; a malformed document's error gives the byte offset and
// what was wrong there.
Result<nlohmann::json> ParseJson(std::string_view text, const std::string& source);

Result<DetectedPerson> PersonFromJson(const nlohmann::json& person, const PersonFields& fields,
                                      const std::string& where);

// An OpenPose document as OpenPose writes it: {"people": [person...]} with
// kOpenPoseFields; an empty list is a frame with no person. frame_number is 0.
Result<KeypointFrame> FrameFromOpenPoseJson(const nlohmann::json& doc, const std::string& where);

}  // namespace mocapnet
