// The fast path of ParseJson (keypoint_json.h): small documents are parsed
// with simdjson (SIMD scanning and exact number conversion, several times
// faster than nlohmann's lexer and strtod, which took about two thirds of a
// single-frame request's parse) and then built as the nlohmann::json value
// nlohmann's own parser would give, number kinds included (a non-negative
// integer is unsigned, a negative one signed, anything else a double).
//
// It calls `keep` with the events nlohmann's callback parser would report,
// at the same depths and in the same order (object_start, key, value,
// object_end, array_start, array_end), so that the caller's bounds see the
// same document either way. It gives up, returning nothing, whenever the
// answer could differ from nlohmann's: when simdjson refuses the text (a
// malformed document, an integer beyond 64 bits, a number out of double's
// range, nesting deeper than `max_depth`, text longer than
// kFastParseMaxBytes), when the text may hold the integer -0 (signed in
// nlohmann, where simdjson cannot tell it from 0) or when `keep` refuses an
// event. The caller then parses
// with nlohmann, which gives the errors and bounds their usual wording; the
// callbacks it got from this path are to be forgotten.
//
// Memory: simdjson's buffers take about 15 bytes per byte of text, for the
// length of the call only (hence the size bound).
//
// Thread safety: a pure function (each call has its own parser).
#pragma once

#include <cstddef>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>

namespace mocapnet::json_fast_parse {

inline constexpr size_t kFastParseMaxBytes = 16 << 10;

using Keep = std::function<bool(int depth, nlohmann::json::parse_event_t event, nlohmann::json& parsed)>;

std::optional<nlohmann::json> Parse(std::string_view text, int max_depth, const Keep& keep);

}  // namespace mocapnet::json_fast_parse
