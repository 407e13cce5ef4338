#include "frame_reply.h"

#include <cmath>

#include "mocapnet/bvh.h"

namespace mocapnet::server {

namespace {

using nlohmann::json;

// A row value rounded as the BVH writer rounds, so a row equals its line in the BVH; never -0.
double RowValue(double v) {
  constexpr double kScale = 1e4;
  static_assert(kBvhDecimals == 4, "RowValue rounds to the BVH writer's decimals");
  const double r = std::round(v * kScale) / kScale;
  return r == 0.0 ? 0.0 : r;
}

double Heading(const PoseEstimate& estimate) { return std::round(estimate.heading_degrees * 100.0) / 100.0; }

bool Estimated(const PoseEstimate* estimate) { return estimate && estimate->result == FrameResult::kOk; }

// What an estimate reply says of the request's frame whose estimate is `s`
// (-1: no person): its result, estimate and row.
struct EstimatedFrame {
  const char* result;
  const PoseEstimate* estimate;
  const Row* row;
};
EstimatedFrame FrameOf(const EstimateReplyParts& p, int s) {
  if (s < 0) return {"no_person", nullptr, nullptr};
  const PoseEstimate& e = p.estimates[s];
  return {ResultName(e.result), &e, Estimated(&e) ? &e.channels : nullptr};
}

}  // namespace

const char* ResultName(FrameResult result) { return result == FrameResult::kOk ? "ok" : "too_few_points"; }

json FrameJson(const char* result, const PoseEstimate* estimate, std::span<const std::string> classes, const Row* row) {
  json out = {{"result", result}};
  if (Estimated(estimate)) {
    out["class"] = classes[estimate->class_index];
    out["heading"] = Heading(*estimate);
  }
  if (!row) {
    out["row"] = nullptr;
    return out;
  }
  json values = json::array();
  values.get_ref<json::array_t&>().reserve(row->size());
  for (double v : *row) values.push_back(RowValue(v));
  out["row"] = std::move(values);
  return out;
}

void WriteFrame(const char* result, const PoseEstimate* estimate, std::span<const std::string> classes, const Row* row,
                JsonText* out) {
  out->BeginObject();  // keys in the DOM's order: class, heading, result, row
  if (Estimated(estimate)) {
    out->Key("class").String(classes[estimate->class_index]);
    out->Key("heading").Number(Heading(*estimate));
  }
  out->Key("result").String(result);
  out->Key("row");
  if (row) {
    out->BeginArray();
    for (double v : *row) out->Number(RowValue(v));
    out->EndArray();
  } else {
    out->Null();
  }
  out->EndObject();
}

std::string EstimateReplyText(const EstimateReplyParts& p) {
  constexpr size_t kBytesPerFrame = 1600;  // 132 values of up to 10 characters, and the frame's fields
  JsonText out;
  out.Reserve(256 + kBytesPerFrame * p.source.size());
  out.BeginObject().Key("frames").BeginArray();  // keys in the DOM's order
  for (const int s : p.source) {
    const EstimatedFrame f = FrameOf(p, s);
    WriteFrame(f.result, f.estimate, p.classes, f.row, &out);
  }
  out.EndArray();
  out.Key("lambda").Number(p.lambda);
  out.Key("proportions").String(p.proportions);
  out.Key("refine").Raw(p.refine_json);
  out.Key("timing").BeginObject();
  out.Key("estimate_ms").Number(p.estimate_ms);
  out.Key("parse_ms").Number(p.parse_ms);
  out.Key("refine_ms").Number(p.refine_ms);
  const double total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - p.start).count();
  out.Key("total_ms").Number(total_ms);
  out.EndObject().EndObject();
  return out.Take();
}

json EstimateReplyJson(const EstimateReplyParts& p, double total_ms) {
  json frames = json::array();
  for (const int s : p.source) {
    const EstimatedFrame f = FrameOf(p, s);
    frames.push_back(FrameJson(f.result, f.estimate, p.classes, f.row));
  }
  return {{"lambda", p.lambda},
          {"frames", std::move(frames)},
          {"refine", json::parse(p.refine_json)},
          {"proportions", p.proportions},
          {"timing", {{"parse_ms", p.parse_ms}, {"estimate_ms", p.estimate_ms}, {"refine_ms", p.refine_ms},
                      {"total_ms", total_ms}}}};
}

}  // namespace mocapnet::server
