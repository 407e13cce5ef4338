#include "mocapnet/mmpose_json.h"

#include <algorithm>
#include <climits>

#include "keypoint_read.h"
#include "mocapnet/keypoint_json.h"

namespace mocapnet {

namespace {

using json = nlohmann::json;
using keypoint_read::NumberAsFloat;
using keypoint_read::TypeName;

const json* FindArray(const json& object, const char* field, const std::string& where, Status* error) {
  const auto it = object.find(field);
  if (it == object.end()) {
    *error = Status::InvalidArgument(where + ": no \"" + field + "\" array");
    return nullptr;
  }
  if (!it->is_array()) {
    *error = Status::InvalidArgument(where + " " + field + ": is " + TypeName(*it) + ", expected an array");
    return nullptr;
  }
  return &*it;
}

// {"keypoints": [[x, y], ...], "keypoint_scores": [s, ...], ...}; other
// fields (bbox, bbox_score) are ignored. Scores above 1 count as 1: the
// scores of SimCC heads (RTMPose) are not bounded by 1.
Status ReadMmposeInstance(const json& instance, const std::string& where, DetectedPerson* out) {
  if (!instance.is_object()) {
    return Status::InvalidArgument(where + ": is " + TypeName(instance) + ", expected an object");
  }
  Status error;
  const json* points = FindArray(instance, "keypoints", where, &error);
  if (!points) return error;
  const json* scores = FindArray(instance, "keypoint_scores", where, &error);
  if (!scores) return error;
  if (scores->size() != points->size()) {
    return Status::InvalidArgument(where + ": " + std::to_string(scores->size()) + " keypoint_scores for " +
                                   std::to_string(points->size()) + " keypoints, expected one score per keypoint");
  }
  if (!KeypointFormatForPoints(static_cast<int>(points->size()), &out->format)) {
    return Status::InvalidArgument(where + " keypoints: has " + std::to_string(points->size()) +
                                   " points, expected " + KeypointFormatSizes(1));
  }
  out->body.assign(3 * points->size(), 0.0f);
  for (size_t i = 0; i < points->size(); ++i) {
    const json& point = (*points)[i];
    const std::string at = where + " keypoints[" + std::to_string(i) + "]";
    if (!point.is_array() || point.size() != 2) {
      return Status::InvalidArgument(at + " is " + DescribeJsonValue(point) + ", expected [x, y]");
    }
    MOCAPNET_RETURN_IF_ERROR(NumberAsFloat(point[0], at + "[0]", &out->body[3 * i]));
    MOCAPNET_RETURN_IF_ERROR(NumberAsFloat(point[1], at + "[1]", &out->body[3 * i + 1]));
    float score = 0;
    const std::string score_at = where + " keypoint_scores[" + std::to_string(i) + "]";
    MOCAPNET_RETURN_IF_ERROR(NumberAsFloat((*scores)[i], score_at, &score));
    if (!(score >= 0.0f)) return Status::InvalidArgument(score_at + " is " + (*scores)[i].dump() + ", expected >= 0");
    out->body[3 * i + 2] = std::min(score, 1.0f);
  }
  return Status::Ok();
}

Status ReadMmposeInstances(const json& instances, const std::string& where, KeypointFrame* frame) {
  frame->people.resize(instances.size());
  for (size_t k = 0; k < instances.size(); ++k) {
    MOCAPNET_RETURN_IF_ERROR(
        ReadMmposeInstance(instances[k], where + " instance " + std::to_string(k), &frame->people[k]));
  }
  return Status::Ok();
}

}  // namespace

// A video's file: [{"frame_id": 0, "instances": [...]}, ...]; an image's
// file: the list of its instances ([] is a frame without a person).
Result<std::vector<KeypointFrame>> FramesFromMmposeJson(const json& doc, const std::string& source) {
  const bool video = !doc.empty() && doc[0].is_object() && doc[0].contains("instances");
  if (!video) {
    std::vector<KeypointFrame> frames(1);
    MOCAPNET_RETURN_IF_ERROR(ReadMmposeInstances(doc, source, &frames[0]));
    return frames;
  }
  std::vector<KeypointFrame> frames(doc.size());
  for (size_t f = 0; f < doc.size(); ++f) {
    const std::string where = source + " frame " + std::to_string(f);
    if (!doc[f].is_object()) return Status::InvalidArgument(where + ": is " + TypeName(doc[f]) + ", expected an object");
    Status error;
    const json* instances = FindArray(doc[f], "instances", where, &error);
    if (!instances) return error;
    frames[f].frame_number = static_cast<int>(f);
    if (const auto id = doc[f].find("frame_id"); id != doc[f].end()) {
      if (!id->is_number_integer() || id->get<long long>() < 0 || id->get<long long>() > INT_MAX) {
        return Status::InvalidArgument(where + " frame_id: is " + DescribeJsonValue(*id) +
                                       ", expected a non-negative integer");
      }
      frames[f].frame_number = id->get<int>();
    }
    MOCAPNET_RETURN_IF_ERROR(ReadMmposeInstances(*instances, where, &frames[f]));
  }
  return frames;
}


}  // namespace mocapnet
