// Body proportions: how a performer's segment lengths differ from the
// canonical armature's, as one factor per segment, left and right alike.
//
// Segments and the joints whose rest offset (from their parent) each factor
// scales (canonical armature, armature.h):
//   spine           abdomen, chest, neck   (hip to the base of the neck)
//   neck            head                   (neck to head)
//   shoulder_width  rShldr, lShldr         (collar to shoulder joint)
//   upper_arm       rForeArm, lForeArm     (shoulder to elbow)
//   forearm         rHand, lHand           (elbow to wrist)
//   hip_width       rButtock, lButtock     (hip to buttock)
//   thigh           rShin, lShin           (hip joint to knee)
//   shin            rFoot, lFoot           (knee to ankle)
// Hands, feet, collars and the head's points keep their lengths.
//
// Used by the training generator's proportion variants (offline/dataset.h)
// and by the refinement's kinematics (refine.h): the refinement may fit the
// pose through the performer's lengths while the output stays on the
// canonical armature (the same offsets, only the channels change).
//
// Text form (command lines): "thigh=1.1,shin=1.08,upper_arm=0.92", segments
// not named stay 1. File form: a JSON object of the same names and factors,
// {"thigh": 1.1, "shin": 1.08}. Every factor must lie in
// [kMinProportion, kMaxProportion].
//
// Thread safety: plain values and pure functions.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "mocapnet/armature.h"
#include "mocapnet/status.h"

namespace mocapnet {

inline constexpr int kProportionSegments = 8;
inline constexpr double kMinProportion = 0.5, kMaxProportion = 1.5;

struct BodyProportions {
  std::array<double, kProportionSegments> factors = {1, 1, 1, 1, 1, 1, 1, 1};  // order of the table above
  bool canonical() const;  // every factor exactly 1
};

// "spine", "neck", ... (the table's order).
std::string_view ProportionSegmentName(int segment);
// The segment whose factor scales joint `joint`'s offset, or -1.
int ProportionSegmentOfJoint(int joint);

// The canonical armature with every segment's offsets times its factor.
Armature ScaledArmature(const BodyProportions& proportions);

// Every factor finite and in [kMinProportion, kMaxProportion]; the message
// names the segment: "proportions.thigh must be in [0.5, 1.5], got 2".
Status ValidateBodyProportions(const BodyProportions& proportions);
// The text form; refuses an unknown or repeated segment, a malformed number
// or a factor out of range, naming it.
Result<BodyProportions> ParseBodyProportions(std::string_view text);
// The text form of every segment ("spine=1,neck=1,...", 3 decimals):
// ParseBodyProportions reads it back.
std::string FormatBodyProportions(const BodyProportions& proportions);
// The file form; errors name the file and the key.
Result<BodyProportions> ReadBodyProportionsFile(const std::string& path);

}  // namespace mocapnet
