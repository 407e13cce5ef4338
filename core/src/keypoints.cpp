#include "mocapnet/keypoints.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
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

// Detector body point i -> internal point, or kUnused.
constexpr int kUnused = -1;
using namespace keypoints;  // the Body enum, in the tables below
constexpr int kCoco18Targets[18] = {kNose, kNeck, kRShoulder, kRElbow, kRWrist, kLShoulder, kLElbow, kLWrist,
                                    kRHip, kRKnee, kRAnkle, kLHip, kLKnee, kLAnkle, kREye, kLEye, kREar, kLEar};
constexpr int kCoco17Targets[17] = {kNose,   kLEye,   kREye, kLEar,  kREar,  kLShoulder, kRShoulder,
                                    kLElbow, kRElbow, kLWrist, kRWrist, kLHip, kRHip,   kLKnee,
                                    kRKnee,  kLAnkle, kRAnkle};
constexpr int kHalpe26Targets[26] = {kNose,   kLEye,   kREye,   kLEar,  kREar,   kLShoulder, kRShoulder,
                                     kLElbow, kRElbow, kLWrist, kRWrist, kLHip,  kRHip,      kLKnee,
                                     kRKnee,  kLAnkle, kRAnkle, kUnused, kNeck,  kMidHip,    kLBigToe,
                                     kRBigToe, kLSmallToe, kRSmallToe, kLHeel, kRHeel};
constexpr int kMediaPipe33Targets[33] = {
    kNose,   kUnused, kLEye,   kUnused, kUnused, kREye,   kUnused, kLEar,   kREar,   kUnused, kUnused,
    kLShoulder, kRShoulder, kLElbow, kRElbow, kLWrist, kRWrist, kUnused, kUnused, kUnused, kUnused, kUnused,
    kUnused, kLHip, kRHip,   kLKnee,  kRKnee,  kLAnkle, kRAnkle, kLHeel,  kRHeel,  kLBigToe, kRBigToe};

template <int N>
constexpr std::array<int, N> Identity() {
  std::array<int, N> t{};
  for (int i = 0; i < N; ++i) t[i] = i;
  return t;
}
constexpr std::array<int, kBodyPoints> kBody25Targets = Identity<kBodyPoints>();
constexpr std::array<int, kPointCount> kInternalTargets = Identity<kPointCount>();

constexpr int kWholeBodyPoints = 133, kWholeBodyLeftHand = 91, kWholeBodyRightHand = 112;
// COCO-17, then the feet, the face (unused) and two OpenPose-ordered hands.
constexpr std::array<int, kWholeBodyPoints> WholeBodyTargets() {
  std::array<int, kWholeBodyPoints> t{};
  for (int& target : t) target = kUnused;
  for (int i = 0; i < 17; ++i) t[i] = kCoco17Targets[i];
  const int feet[6] = {kLBigToe, kLSmallToe, kLHeel, kRBigToe, kRSmallToe, kRHeel};
  for (int i = 0; i < 6; ++i) t[17 + i] = feet[i];
  for (int h = 0; h < kHandPoints; ++h) {
    t[kWholeBodyLeftHand + kHandSource[h]] = kLeftHandFirst + h;
    t[kWholeBodyRightHand + kHandSource[h]] = kRightHandFirst + h;
  }
  return t;
}
constexpr std::array<int, kWholeBodyPoints> kWholeBodyTargets = WholeBodyTargets();

// One row per format: the one place that says what a layout gives.
struct Layout {
  KeypointFormat format;
  std::string_view name;
  const int* targets;  // `points` entries
  size_t points;
  bool has_hands;      // hand points are among the body points
};
constexpr Layout kLayouts[] = {
    {KeypointFormat::kBody25, "body25", kBody25Targets.data(), kBodyPoints, false},
    {KeypointFormat::kCoco18, "coco18", kCoco18Targets, std::size(kCoco18Targets), false},
    {KeypointFormat::kCoco17, "coco17", kCoco17Targets, std::size(kCoco17Targets), false},
    {KeypointFormat::kInternal, "internal", kInternalTargets.data(), kPointCount, true},
    {KeypointFormat::kHalpe26, "halpe26", kHalpe26Targets, std::size(kHalpe26Targets), false},
    {KeypointFormat::kCocoWholeBody, "coco-wholebody", kWholeBodyTargets.data(), kWholeBodyPoints, true},
    {KeypointFormat::kMediaPipe33, "mediapipe33", kMediaPipe33Targets, std::size(kMediaPipe33Targets), false},
};

const Layout& LayoutOf(KeypointFormat format) {
  for (const Layout& l : kLayouts) {
    if (l.format == format) return l;
  }
  return kLayouts[0];  // unreachable: every format has a row
}

// The internal point a detector's body point `i` lands on (or is, for the
// internal format), kUnused if none; used for mapping and for naming
// points in messages.
int BodyTarget(KeypointFormat format, int i) { return LayoutOf(format).targets[i]; }

// Whether the layout's table maps some point to internal point `target`.
bool Maps(const Layout& layout, int target) {
  return std::find(layout.targets, layout.targets + layout.points, target) != layout.targets + layout.points;
}

// Points a layout lacks but derives as midpoints (as detectors define them).
struct Derivation {
  int target, a, b;
};
constexpr Derivation kDerivations[] = {{kMidHip, kRHip, kLHip}, {kNeck, kRShoulder, kLShoulder}};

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
    const int target = BodyTarget(person.format, i);
    return "body point " + std::to_string(i) + " (" +
           (target == kUnused ? std::string("not used") : std::string(keypoints::PointName(target))) + ")";
  });
}

Status CheckHand(const std::vector<float>& hand, const char* side, KeypointFormat format) {
  if (hand.empty()) return Status::Ok();
  // Internal and COCO-WholeBody carry their hands among their body points;
  // a second source for the same points would be ambiguous.
  if (KeypointFormatHasHands(format)) {
    return Status::InvalidArgument(std::string(side) + " hand must be empty for the " +
                                   std::string(KeypointFormatName(format)) +
                                   " format, whose body points include the hands");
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
    if (target == kUnused) return;
    const float* t = &values[3 * source];
    if (t[2] >= threshold_) {
      out_->Set(target, static_cast<float>((t[0] - camera_.cx) / camera_.fx),
                static_cast<float>((t[1] - camera_.cy) / camera_.fy), t[2]);
    } else {
      out_->Hide(target);
    }
  }

  // Internal point `target` <- midpoint of internal points a and b, visible
  // only when both are (a midpoint of a guess is a worse guess).
  void Derive(int target, int a, int b) const {
    if (out_->visible(a) && out_->visible(b)) {
      out_->Set(target, 0.5f * (out_->u(a) + out_->u(b)), 0.5f * (out_->v(a) + out_->v(b)),
                std::min(out_->confidence(a), out_->confidence(b)));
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

// Pixel triplet of internal point p with its confidence if visible, else 0, 0, 0.
std::array<float, 3> PixelTriplet(const Keypoints2D& points, int p, const Camera& camera) {
  if (!points.visible(p)) return {0.0f, 0.0f, 0.0f};
  return {static_cast<float>(points.u(p) * camera.fx + camera.cx),
          static_cast<float>(points.v(p) * camera.fy + camera.cy), points.confidence(p)};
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

std::string_view KeypointFormatName(KeypointFormat format) { return LayoutOf(format).name; }

bool ParseKeypointFormat(std::string_view name, KeypointFormat* format) {
  for (const Layout& l : kLayouts) {
    if (name == l.name) {
      *format = l.format;
      return true;
    }
  }
  return false;
}

std::string KeypointFormatNames() {
  std::string out;
  for (const Layout& l : kLayouts) out += (out.empty() ? "\"" : ", \"") + std::string(l.name) + "\"";
  return out;
}

std::string KeypointFormatSizes(int values_per_point) {
  std::string out;
  for (size_t i = 0; i < std::size(kLayouts); ++i) {
    out += i == 0 ? "" : i + 1 == std::size(kLayouts) ? " or " : ", ";
    out += std::to_string(values_per_point * kLayouts[i].points) + " (" + std::string(kLayouts[i].name) + ")";
  }
  return out;
}

int KeypointFormatPoints(KeypointFormat format) { return static_cast<int>(LayoutOf(format).points); }

bool KeypointFormatForPoints(int points, KeypointFormat* format) {
  for (const Layout& l : kLayouts) {
    if (static_cast<int>(l.points) == points) {
      *format = l.format;
      return true;
    }
  }
  return false;
}

bool KeypointFormatHasHands(KeypointFormat format) { return LayoutOf(format).has_hands; }

PointMask LayoutPoints(KeypointFormat format, bool hands) {
  const Layout& layout = LayoutOf(format);
  PointMask mask{};
  for (size_t i = 0; i < layout.points; ++i) {
    if (layout.targets[i] != kUnused) mask[layout.targets[i]] = true;
  }
  for (const Derivation& d : kDerivations) mask[d.target] = mask[d.target] || (mask[d.a] && mask[d.b]);
  if (hands && !layout.has_hands) {
    for (int h = 0; h < 2 * kHandPoints; ++h) mask[kLeftHandFirst + h] = true;
  }
  return mask;
}

bool ParseLayout(std::string_view name, KeypointFormat* format, bool* hands) {
  *hands = name == "body25-hands";
  if (*hands) {
    *format = KeypointFormat::kBody25;
    return true;
  }
  return ParseKeypointFormat(name, format);
}

void ApplyPointMask(const PointMask& mask, Keypoints2D* points) {
  for (int p = 0; p < kPointCount; ++p) {
    if (!mask[p]) points->Hide(p);
  }
}

std::string_view CoordinatesName(Coordinates coordinates) {
  switch (coordinates) {
    case Coordinates::kAuto: return "auto";
    case Coordinates::kNormalized: return "normalized";
    case Coordinates::kPixels: return "pixels";
  }
  return "auto";
}

bool ParseCoordinates(std::string_view name, Coordinates* coordinates) {
  for (Coordinates c : {Coordinates::kAuto, Coordinates::kNormalized, Coordinates::kPixels}) {
    if (name == CoordinatesName(c)) {
      *coordinates = c;
      return true;
    }
  }
  return false;
}

namespace {
bool CoordinatesInNormalizedRange(const std::vector<float>& values) {
  for (size_t k = 0; k < values.size(); ++k) {
    if (k % 3 == 2 || !std::isfinite(values[k])) continue;
    if (values[k] < kNormalizedMin || values[k] > kNormalizedMax) return false;
  }
  return true;
}

void ScaleTriplets(float sx, float sy, std::vector<float>* values) {
  for (size_t k = 0; k + 2 < values->size(); k += 3) {
    (*values)[k] *= sx;
    (*values)[k + 1] *= sy;
  }
}
}  // namespace

Coordinates ResolveCoordinates(Coordinates requested, const std::vector<const DetectedPerson*>& people) {
  if (requested != Coordinates::kAuto) return requested;
  for (const DetectedPerson* p : people) {
    for (const std::vector<float>* values : {&p->body, &p->left_hand, &p->right_hand}) {
      if (!CoordinatesInNormalizedRange(*values)) return Coordinates::kPixels;
    }
  }
  return Coordinates::kNormalized;
}

void NormalizedToPixels(int width, int height, DetectedPerson* person) {
  for (std::vector<float>* values : {&person->body, &person->left_hand, &person->right_hand}) {
    ScaleTriplets(static_cast<float>(width), static_cast<float>(height), values);
  }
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
  for (const Derivation& d : kDerivations) {
    if (!Maps(LayoutOf(person.format), d.target)) mapper.Derive(d.target, d.a, d.b);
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
