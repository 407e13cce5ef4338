#include "mocapnet/keypoints.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

// ObservablePoints is defined in observable_points.cpp.

namespace mocapnet {

namespace {

using keypoints::kBodyPoints;
using keypoints::kHandPoints;
using keypoints::kOpenPoseHandPoints;
using keypoints::kPointCount;

constexpr std::string_view kPointNames[kPointCount] = {
    // Body, BODY25 order.
    "nose", "neck", "rshoulder", "relbow", "rwrist", "lshoulder", "lelbow", "lwrist", "midhip",
    "rhip", "rknee", "rankle", "lhip", "lknee", "lankle", "reye", "leye", "rear", "lear",
    "lbigtoe", "lsmalltoe", "lheel", "rbigtoe", "rsmalltoe", "rheel",
    // Left hand.
    "lhand.wrist", "lhand.thumb1", "lhand.thumb2", "lhand.thumb_end",
    "lhand.index1", "lhand.index2", "lhand.index_end", "lhand.mid1", "lhand.mid2", "lhand.mid_end",
    "lhand.ring1", "lhand.ring2", "lhand.ring_end", "lhand.pinky1", "lhand.pinky2", "lhand.pinky_end",
    // Right hand.
    "rhand.wrist", "rhand.thumb1", "rhand.thumb2", "rhand.thumb_end",
    "rhand.index1", "rhand.index2", "rhand.index_end", "rhand.mid1", "rhand.mid2", "rhand.mid_end",
    "rhand.ring1", "rhand.ring2", "rhand.ring_end", "rhand.pinky1", "rhand.pinky2", "rhand.pinky_end",
};

// OpenPose hand point names, only used in error messages.
constexpr std::string_view kOpenPoseHandNames[kOpenPoseHandPoints] = {
    "wrist",     "thumb_cmc", "thumb_mcp", "thumb_ip",  "thumb_tip", "index_mcp", "index_pip",
    "index_dip", "index_tip", "middle_mcp", "middle_pip", "middle_dip", "middle_tip", "ring_mcp",
    "ring_pip",  "ring_dip",  "ring_tip",  "pinky_mcp", "pinky_pip", "pinky_dip", "pinky_tip"};

// Internal hand point h <- OpenPose hand point kHandSource[h]. The armature's
// fingers have two bones and an end site, so MCP, PIP and DIP are used and
// the OpenPose tips (4 8 12 16 20) are dropped.
constexpr int kHandSource[kHandPoints] = {0, 1, 2, 3, 5, 6, 7, 9, 10, 11, 13, 14, 15, 17, 18, 19};

// Detector body point i -> internal body point.
constexpr int kCoco18ToBody25[18] = {
    keypoints::kNose,   keypoints::kNeck,   keypoints::kRShoulder, keypoints::kRElbow,
    keypoints::kRWrist, keypoints::kLShoulder, keypoints::kLElbow, keypoints::kLWrist,
    keypoints::kRHip,   keypoints::kRKnee,  keypoints::kRAnkle,    keypoints::kLHip,
    keypoints::kLKnee,  keypoints::kLAnkle, keypoints::kREye,      keypoints::kLEye,
    keypoints::kREar,   keypoints::kLEar};
constexpr int kCoco17ToBody25[17] = {
    keypoints::kNose,      keypoints::kLEye,      keypoints::kREye,   keypoints::kLEar,
    keypoints::kREar,      keypoints::kLShoulder, keypoints::kRShoulder, keypoints::kLElbow,
    keypoints::kRElbow,    keypoints::kLWrist,    keypoints::kRWrist, keypoints::kLHip,
    keypoints::kRHip,      keypoints::kLKnee,     keypoints::kRKnee,  keypoints::kLAnkle,
    keypoints::kRAnkle};

// The internal point a detector's body point `i` lands on (or is, for the
// internal format); used for mapping and for naming points in messages.
int BodyTarget(KeypointFormat format, int i) {
  switch (format) {
    case KeypointFormat::kBody25:
    case KeypointFormat::kInternal: return i;
    case KeypointFormat::kCoco18: return kCoco18ToBody25[i];
    case KeypointFormat::kCoco17: return kCoco17ToBody25[i];
  }
  return i;
}

std::string FormatFloat(float value) {
  if (std::isnan(value)) return "NaN";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", static_cast<double>(value));
  return buffer;
}

// Checks that every triplet of `values` is finite with a confidence in
// [0, 1]. `point_label(i)` names triplet i ("body point 7 (lwrist)").
template <class Label>
Status CheckTriplets(const std::vector<float>& values, Label point_label) {
  static constexpr const char* kComponents[3] = {"x", "y", "confidence"};
  for (size_t k = 0; k < values.size(); ++k) {
    const float value = values[k];
    const int point = static_cast<int>(k / 3);
    if (!std::isfinite(value)) {
      return Status::InvalidArgument(point_label(point) + " " + kComponents[k % 3] + " is " +
                                     FormatFloat(value) + ", expected a finite number");
    }
    if (k % 3 == 2 && (value < 0.0f || value > 1.0f)) {
      return Status::InvalidArgument(point_label(point) + " confidence " + FormatFloat(value) +
                                     " is outside [0, 1]");
    }
  }
  return Status::Ok();
}

Status CheckBody(const DetectedPerson& person) {
  const int points = KeypointFormatPoints(person.format);
  const size_t expected = 3 * static_cast<size_t>(points);
  if (person.body.size() != expected) {
    return Status::InvalidArgument("body has " + std::to_string(person.body.size()) +
                                   " values, expected " + std::to_string(expected) + " (" +
                                   std::to_string(points) + " " +
                                   std::string(KeypointFormatName(person.format)) + " points x 3)");
  }
  return CheckTriplets(person.body, [&](int i) {
    return "body point " + std::to_string(i) + " (" +
           std::string(keypoints::PointName(BodyTarget(person.format, i))) + ")";
  });
}

Status CheckHand(const std::vector<float>& hand, const char* side, KeypointFormat format) {
  if (hand.empty()) return Status::Ok();
  // The internal format carries its hands among its 57 points; a second
  // source for the same points would be ambiguous.
  if (format == KeypointFormat::kInternal) {
    return Status::InvalidArgument(std::string(side) +
                                   " hand must be empty for the internal format, whose 57 points include the hands");
  }
  if (hand.size() != 3 * kOpenPoseHandPoints) {
    return Status::InvalidArgument(std::string(side) + " hand has " + std::to_string(hand.size()) +
                                   " values, expected 0 or 63 (21 OpenPose hand points x 3)");
  }
  return CheckTriplets(hand, [&](int i) {
    return std::string(side) + " hand point " + std::to_string(i) + " (" +
           std::string(kOpenPoseHandNames[i]) + ")";
  });
}

// Maps detector triplets to camera-normalized points.
class Mapper {
 public:
  Mapper(const Camera& camera, float threshold, Keypoints2D* out)
      : camera_(camera), threshold_(threshold), out_(out) {}

  // Internal point `target` <- triplet `source` of `values`.
  void Map(const std::vector<float>& values, int source, int target) const {
    const float* t = &values[3 * source];
    if (t[2] >= threshold_) {
      out_->Set(target, static_cast<float>((t[0] - camera_.cx) / camera_.fx),
                static_cast<float>((t[1] - camera_.cy) / camera_.fy));
    } else {
      out_->Hide(target);
    }
  }

  // Internal point `target` <- midpoint of internal points a and b, visible
  // only when both are (a midpoint of a guess is a worse guess).
  void Derive(int target, int a, int b) const {
    if (out_->visible(a) && out_->visible(b)) {
      out_->Set(target, 0.5f * (out_->u(a) + out_->u(b)), 0.5f * (out_->v(a) + out_->v(b)));
    } else {
      out_->Hide(target);
    }
  }

  void MapHand(const std::vector<float>& hand, int first) const {
    if (hand.empty()) return;  // Keypoints2D starts all invisible
    for (int h = 0; h < kHandPoints; ++h) Map(hand, kHandSource[h], first + h);
  }

 private:
  const Camera& camera_;
  const float threshold_;
  Keypoints2D* const out_;
};

// Pixel triplet of internal point p: confidence 1 if visible, else 0, 0, 0.
std::array<float, 3> PixelTriplet(const Keypoints2D& points, int p, const Camera& camera) {
  if (!points.visible(p)) return {0.0f, 0.0f, 0.0f};
  return {static_cast<float>(points.u(p) * camera.fx + camera.cx),
          static_cast<float>(points.v(p) * camera.fy + camera.cy), 1.0f};
}

std::vector<float> HandPixels(const Keypoints2D& points, int first, const Camera& camera) {
  std::vector<float> hand(3 * kOpenPoseHandPoints, 0.0f);  // the tips stay invisible
  for (int h = 0; h < kHandPoints; ++h) {
    const std::array<float, 3> t = PixelTriplet(points, first + h, camera);
    std::copy(t.begin(), t.end(), hand.begin() + 3 * kHandSource[h]);
  }
  return hand;
}

}  // namespace

namespace keypoints {
std::string_view PointName(int point) {
  if (point < 0 || point >= kPointCount) return "invalid";
  return kPointNames[point];
}
}  // namespace keypoints

int Keypoints2D::VisibleCount() const {
  int count = 0;
  for (int p = 0; p < keypoints::kPointCount; ++p) count += visible(p) ? 1 : 0;
  return count;
}

std::string_view KeypointFormatName(KeypointFormat format) {
  switch (format) {
    case KeypointFormat::kBody25: return "body25";
    case KeypointFormat::kCoco18: return "coco18";
    case KeypointFormat::kCoco17: return "coco17";
    case KeypointFormat::kInternal: return "internal";
  }
  return "unknown";
}

bool ParseKeypointFormat(std::string_view name, KeypointFormat* format) {
  for (KeypointFormat f : {KeypointFormat::kBody25, KeypointFormat::kCoco18, KeypointFormat::kCoco17,
                           KeypointFormat::kInternal}) {
    if (name == KeypointFormatName(f)) {
      *format = f;
      return true;
    }
  }
  return false;
}

int KeypointFormatPoints(KeypointFormat format) {
  switch (format) {
    case KeypointFormat::kBody25: return 25;
    case KeypointFormat::kCoco18: return 18;
    case KeypointFormat::kCoco17: return 17;
    case KeypointFormat::kInternal: return kPointCount;
  }
  return 0;
}

Result<Keypoints2D> ToInternal(const DetectedPerson& person, const Camera& camera, float confidence_threshold,
                               const std::string& where) {
  if (Status s = camera.Validate(); !s.ok()) return s.WithContext(where + ": camera");
  // A threshold of 0 would turn OpenPose's "not found" (0, 0, 0) into a
  // visible point at the image corner.
  if (!(confidence_threshold > 0.0f && confidence_threshold <= 1.0f)) {
    return Status::InvalidArgument(where + ": confidence threshold " + FormatFloat(confidence_threshold) +
                                   " must be in (0, 1]");
  }
  if (Status s = CheckBody(person); !s.ok()) return s.WithContext(where);
  if (Status s = CheckHand(person.left_hand, "left", person.format); !s.ok()) return s.WithContext(where);
  if (Status s = CheckHand(person.right_hand, "right", person.format); !s.ok()) return s.WithContext(where);

  Keypoints2D out;
  const Mapper mapper(camera, confidence_threshold, &out);
  const int points = KeypointFormatPoints(person.format);
  for (int i = 0; i < points; ++i) mapper.Map(person.body, i, BodyTarget(person.format, i));
  // Derived points are computed from the already mapped (and thresholded)
  // sources, after the loop above has placed them.
  if (person.format == KeypointFormat::kCoco18 || person.format == KeypointFormat::kCoco17) {
    mapper.Derive(keypoints::kMidHip, keypoints::kRHip, keypoints::kLHip);
  }
  if (person.format == KeypointFormat::kCoco17) {
    mapper.Derive(keypoints::kNeck, keypoints::kRShoulder, keypoints::kLShoulder);
  }
  mapper.MapHand(person.left_hand, keypoints::kLeftHandFirst);
  mapper.MapHand(person.right_hand, keypoints::kRightHandFirst);
  return out;
}

DetectedPerson ToBody25(const Keypoints2D& points, const Camera& camera) {
  DetectedPerson person;
  person.format = KeypointFormat::kBody25;
  person.body.reserve(3 * kBodyPoints);
  for (int p = 0; p < kBodyPoints; ++p) {
    const std::array<float, 3> t = PixelTriplet(points, p, camera);
    person.body.insert(person.body.end(), t.begin(), t.end());
  }
  person.left_hand = HandPixels(points, keypoints::kLeftHandFirst, camera);
  person.right_hand = HandPixels(points, keypoints::kRightHandFirst, camera);
  return person;
}

}  // namespace mocapnet
