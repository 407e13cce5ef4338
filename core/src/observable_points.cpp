// The 3D definition of every internal 2D point on the canonical armature.
#include <array>

#include "mocapnet/armature.h"
#include "mocapnet/keypoints.h"
#include "mocapnet/observable_points.h"

namespace mocapnet {

namespace {

// How a point is found on the posed armature.
struct PointSource {
  const char* joint;        // a joint or end site ...
  const char* other;        // ... the midpoint with this one, if set ...
  Eigen::Vector3d offset;   // ... or this offset (mm) in `joint`'s frame
};

// Offsets are estimates from human proportions on the canonical skeleton:
// the nose 50 mm below and 30 mm in front of the eyes (which sit at y=80.5,
// z=80.5 in the head frame), the ears 70 mm to each side of the eye midline,
// level with the nose bridge and 85 mm behind the eyes; small toes 45 mm
// outward of and 25 mm behind the big toe (the foot's end site), heels 50 mm
// below and 50 mm behind the ankle.
constexpr double kEyeMidX = 2.4384;
const PointSource kBodySources[keypoints::kBodyPoints] = {
    {"head", nullptr, {kEyeMidX, 30.0, 110.0}},   // nose
    {"rShldr", "lShldr", {0, 0, 0}},              // neck: detectors put it between the shoulders
    {"rShldr", nullptr, {0, 0, 0}},
    {"rForeArm", nullptr, {0, 0, 0}},
    {"rHand", nullptr, {0, 0, 0}},
    {"lShldr", nullptr, {0, 0, 0}},
    {"lForeArm", nullptr, {0, 0, 0}},
    {"lHand", nullptr, {0, 0, 0}},
    {"rThigh", "lThigh", {0, 0, 0}},              // midhip: between the hip joints, as detectors define it
    {"rThigh", nullptr, {0, 0, 0}},
    {"rShin", nullptr, {0, 0, 0}},
    {"rFoot", nullptr, {0, 0, 0}},
    {"lThigh", nullptr, {0, 0, 0}},
    {"lShin", nullptr, {0, 0, 0}},
    {"lFoot", nullptr, {0, 0, 0}},
    {"rightEye", nullptr, {0, 0, 0}},
    {"leftEye", nullptr, {0, 0, 0}},
    {"head", nullptr, {kEyeMidX - 70.0, 80.0, -5.0}},  // rear
    {"head", nullptr, {kEyeMidX + 70.0, 80.0, -5.0}},  // lear
    {"lFoot/End", nullptr, {0, 0, 0}},                // lbigtoe
    {"lFoot", nullptr, {11.221 + 45.0, -37.0, 96.0}},  // lsmalltoe
    {"lFoot", nullptr, {0.0, -50.0, -50.0}},           // lheel
    {"rFoot/End", nullptr, {0, 0, 0}},                // rbigtoe
    {"rFoot", nullptr, {-11.221 - 45.0, -37.0, 96.0}}, // rsmalltoe
    {"rFoot", nullptr, {0.0, -50.0, -50.0}},           // rheel
};

// The armature's hand joints in internal hand-point order.
const char* const kHandJoints[keypoints::kHandPoints] = {
    "Hand", "Thumb1", "Thumb2", "Thumb2/End", "Index1", "Index2", "Index2/End", "Mid1",
    "Mid2", "Mid2/End", "Ring1", "Ring2", "Ring2/End", "Pinky1", "Pinky2", "Pinky2/End"};

std::array<ObservablePointSource, keypoints::kPointCount> Resolve() {
  std::array<ObservablePointSource, keypoints::kPointCount> out;
  for (int p = 0; p < keypoints::kBodyPoints; ++p) {
    out[p].joint = canonical::Joint(kBodySources[p].joint);
    if (kBodySources[p].other) out[p].other = canonical::Joint(kBodySources[p].other);
    out[p].offset = kBodySources[p].offset;
  }
  for (int h = 0; h < keypoints::kHandPoints; ++h) {
    out[keypoints::kLeftHandFirst + h].joint = canonical::Joint(std::string("l") + kHandJoints[h]);
    out[keypoints::kRightHandFirst + h].joint = canonical::Joint(std::string("r") + kHandJoints[h]);
  }
  return out;
}

}  // namespace

const std::array<ObservablePointSource, keypoints::kPointCount>& ObservablePointSources() {
  static const std::array<ObservablePointSource, keypoints::kPointCount> sources = Resolve();
  return sources;
}

std::array<Eigen::Vector3d, keypoints::kPointCount> ObservablePoints(const JointTransforms& pose) {
  const std::array<ObservablePointSource, keypoints::kPointCount>& sources = ObservablePointSources();
  std::array<Eigen::Vector3d, keypoints::kPointCount> points;
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    const ObservablePointSource& s = sources[p];
    if (s.other >= 0) {
      points[p] = 0.5 * (pose.positions[s.joint] + pose.positions[s.other]);
    } else {
      points[p] = pose.positions[s.joint] + pose.rotations[s.joint] * s.offset;
    }
  }
  return points;
}

}  // namespace mocapnet
