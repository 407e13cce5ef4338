// JSON forms of 2D keypoints, for readers of JSON that arrives from outside
// (OpenPose files, service requests).
//
// A person is an object holding a body array of (x, y, confidence)
// triplets in pixels and optional hand arrays (21 OpenPose hand points each;
// empty or missing means no hand). The body format follows from the value
// count: 75 BODY25, 54 COCO-18, 51 COCO-17, 171 internal, 78 Halpe-26, 399
// COCO-WholeBody, 99 MediaPipe-33 (keypoints.h, KeypointFormatForPoints).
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

// Deepest nesting ParseJson accepts. No mocapnet document nests deeper than
// 4 levels; the bound exists because printing or comparing a value recurses
// once per level, so a value nested 60,000 deep overflows a thread's stack.
inline constexpr int kMaxJsonDepth = 64;

// Parses JSON text; a malformed document's error gives the byte offset and
// what was wrong there. A document nested deeper than kMaxJsonDepth is
// refused ("nested deeper than 64 levels"); the parse itself never recurses,
// and values below the bound are discarded as they are read, so the refusal
// costs memory in proportion to what is kept, not to the input.
Result<nlohmann::json> ParseJson(std::string_view text, const std::string& source);

// Bounds a document must keep while it is parsed, so that a hostile one
// costs memory in proportion to the bounds, not to what it asks for: once a
// bound is passed, everything after is discarded as it is read.
struct JsonLimits {
  // The memory the parsed value may take at its peak, estimated as values
  // are read: JsonValueBytes per value, plus two copies of the elements of
  // the largest array at each depth (a vector's growth, and nlohmann's
  // destruction, which moves children onto a stack); 0: no bound.
  size_t max_bytes = 0;
  // The top-level object's array field whose elements are counted ("frames"),
  // and how many it may have; nullptr: none.
  const char* counted_field = nullptr;
  size_t max_counted = 0;
};
enum class JsonLimit { kNone, kBytes, kCounted };
// The same as ParseJson with `limits`; `passed` (when given) says which
// bound refused the document (its error is then kResourceExhausted).
Result<nlohmann::json> ParseJson(std::string_view text, const std::string& source, const JsonLimits& limits,
                                 JsonLimit* passed = nullptr);
// What ParseJson counts for one value as nlohmann::json holds it (64-bit
// libstdc++): the value, plus an object's map, an array's vector, a
// string's heap copy, an object member's map node and key.
size_t JsonValueBytes(nlohmann::json::parse_event_t event, const nlohmann::json& parsed);

// A short, bounded description of a value for error messages: scalars as
// JSON (strings cut to 40 characters), arrays and objects by type and size
// ("an array of 3 values"). Never recurses into the value.
std::string DescribeJsonValue(const nlohmann::json& value);

Result<DetectedPerson> PersonFromJson(const nlohmann::json& person, const PersonFields& fields,
                                      const std::string& where);

// An OpenPose document as OpenPose writes it: {"people": [person...]} with
// kOpenPoseFields; an empty list is a frame with no person. frame_number is 0.
Result<KeypointFrame> FrameFromOpenPoseJson(const nlohmann::json& doc, const std::string& where);

}  // namespace mocapnet
