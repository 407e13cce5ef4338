// The per-frame results of the estimate and session replies, and the
// estimate reply written as text (Service::Estimate, the hot reply).
//
// A frame's result is {"result": "ok" | "too_few_points" | "no_person",
// "class": ..., "heading": ..., "row": [...] | null}: "class" and "heading"
// (degrees, 2 decimals) only when the estimator ran on it ("ok"); "row" the
// canonical armature's 132 channels rounded to the BVH writer's 4 decimals
// (never "-0"), so a row equals the same frame's line in the BVH. Values
// that are not finite are written as null, as nlohmann writes them.
//
// Session replies build frames as nlohmann DOMs (FrameJson: they are
// published to event streams too); the estimate reply is written as text
// (EstimateReplyText), the same document as its DOM would dump to (keys in
// the DOM's sorted order; json_text.h says how numbers are written).
//
// Thread safety: pure functions.
#pragma once

#include <array>
#include <chrono>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>

#include "json_text.h"
#include "mocapnet/armature.h"
#include "mocapnet/estimator.h"

namespace mocapnet::server {

using Row = std::array<double, canonical::kChannelCount>;

// What became of a frame with a person: "ok", or "too_few_points" to
// estimate (then held or interpolated by a sequence: kFilled).
const char* ResultName(FrameResult result);

// One frame's result as a DOM: `estimate` null for "no_person", `row` null
// when there is none to show.
nlohmann::json FrameJson(const char* result, const PoseEstimate* estimate, std::span<const std::string> classes, const Row* row);
// The same written to `out`.
void WriteFrame(const char* result, const PoseEstimate* estimate, std::span<const std::string> classes, const Row* row,
                JsonText* out);

// An estimate request's frames, estimated: the reply's parts.
struct EstimateReplyParts {
  std::span<const std::string> classes;       // the model's class names, by class index
  double lambda = 0;
  std::span<const int> source;              // per frame of the request: its index in `estimates`, or -1 (no person)
  std::span<const PoseEstimate> estimates;
  std::string_view refine_json;             // RefineJson of the request's options, dumped
  std::string_view proportions;             // ProportionsRequest::Describe
  double parse_ms = 0, estimate_ms = 0, refine_ms = 0;
  std::chrono::steady_clock::time_point start;  // the request's arrival: "total_ms" is the time since, at the end of writing
};

// {"frames": [...], "lambda", "proportions", "refine", "timing": {"estimate_ms",
// "parse_ms", "refine_ms", "total_ms"}}, as JSON text.
std::string EstimateReplyText(const EstimateReplyParts& parts);
// The same reply as a DOM (FrameJson frames), with `total_ms`: how the
// service built it before it wrote text, the reference of the tests and of
// request_bench.
nlohmann::json EstimateReplyJson(const EstimateReplyParts& parts, double total_ms);

}  // namespace mocapnet::server
