// Helpers shared by the keypoint readers (keypoint_json.cpp, openpose_json.cpp,
// mmpose_json.cpp, keypoint_csv.cpp, keypoint_io.cpp): bounded quoting for
// messages, a file's text, a JSON number as a float. Internal to the runtime
// library: not part of the public API.
//
// Thread safety: pure functions.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "mocapnet/status.h"

namespace mocapnet::keypoint_read {

// `s` without leading and trailing ASCII whitespace.
std::string_view Trim(std::string_view s);

// ASCII lower case.
std::string Lower(std::string_view s);

// A field as quoted in a message: bounded, so a corrupt file cannot produce
// a huge message.
std::string Quote(std::string_view field);

// "an array", "a string": a JSON value's type for messages.
std::string TypeName(const nlohmann::json& value);

// The last component of a path.
std::string FileName(const std::string& path);

// Like ReadWholeFile (bvh.h), but tells a missing file and a directory apart.
Result<std::string> ReadInputFile(const std::string& path);

// A JSON number that fits a float (checked as a double: converting an
// out-of-range double is undefined behaviour); errors name `at`.
Status NumberAsFloat(const nlohmann::json& value, const std::string& at, float* out);
// The same check without an error: nullopt for anything NumberAsFloat
// refuses. For loops over every value of a request, which then write an
// error's context only when there is an error.
std::optional<float> FloatOf(const nlohmann::json& value);

}  // namespace mocapnet::keypoint_read
