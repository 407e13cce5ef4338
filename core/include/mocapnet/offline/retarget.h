// Retargeting: CMU motion in its other skeleton conventions (cgspeed
// Motionbuilder-friendly and 3dsMax-friendly BVH, raw ASF/AMC) transferred to
// the canonical armature (armature.h), so it can be used like the
// daz-friendly files.
//
// Each convention has a joint correspondence (retarget.cpp, one table per
// convention, with the reasons for its choices): a canonical joint is driven
// by the world rotation of one source joint, and for the bones whose
// direction is matched (lower spine, upper arms, thighs, shins, feet) by the
// source bone from that joint to its child, the "aim". Canonical joints
// without a counterpart (collars, buttocks, eyes, fingers) keep their rest
// rotation relative to their parent, as in the daz-friendly files.
//
// The rest poses differ between conventions (the ASF legs are splayed by 20
// degrees, cgspeed 3dsMax arms hang down, the daz forearms point forward),
// so rotations are not copied. For a matched bone, the constant rotation
// Q = the smallest rotation that turns the source bone's rest direction into
// the canonical bone's rest direction is computed once, and per frame the
// canonical joint's world rotation is W = Ws Q^-1 (Ws the source joint's
// world rotation): the canonical bone then points exactly along the source
// bone, with the twist of the source joint, at its own length. A driven joint
// without an aim takes its parent's Q, which keeps the source's rotation
// relative to the parent (same angle, axis in the canonical frame). Local
// rotations follow as W_parent^-1 W and are written as the canonical Euler
// channels. The root translation is the source root's, scaled by the ratio
// of hip heights (canonical / source; hip height = the root's rest height
// above the hip joints plus thigh and shin length, legs averaged), which
// also converts units and keeps feet on the floor.
//
// Thread safety: free functions over values; the tables are immutable.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "mocapnet/bvh.h"
#include "mocapnet/status.h"

namespace mocapnet {

enum class Convention {
  kCanonical,             // cgspeed daz-friendly: the canonical hierarchy (43 joints, 132 channels)
  kCgspeedMotionBuilder,  // cgspeed Motionbuilder-friendly (Hips, LeftUpLeg, Spine1, ...)
  kCgspeed3dsMax,         // cgspeed 3dsMax-friendly (Hips, LeftHip, Chest2, ...)
  kAsfAmc,                // CMU ASF/AMC as read by asf_amc.h (root, lfemur, thorax, ...)
  kCharacterCreator,      // iClone / Character Creator (RL_BoneRoot, CC_Base_Hip, CC_Base_L_Thigh, ...)
};
inline constexpr Convention kAllConventions[] = {Convention::kCanonical, Convention::kCgspeedMotionBuilder,
                                                 Convention::kCgspeed3dsMax, Convention::kAsfAmc,
                                                 Convention::kCharacterCreator};

// "daz", "cgspeed-mb", "cgspeed-max", "cmu-asf", "cc".
std::string_view ConventionName(Convention convention);

// The Character Creator convention's zero pose is no human rest pose: its
// joint frames put each bone along the bone's own local axis (a calf offset
// is +47.7 along the thigh's Y), so the legs point where the spine does. A
// bone direction alone then leaves the rotation about the bone free, and the
// smallest rotation between the two rest directions (what the other
// conventions use) turned the thighs about 140 degrees about their bones:
// every joint in place, the channels not. Its aimed rows therefore also name
// a twist axis: a local axis of the source joint matched with a canonical
// rest axis (the rig's joints have their Z axis forward, the feet up, when
// the body stands in the canonical rest pose; see retarget.cpp), so the
// segment's whole orientation, not only its direction, is matched; its spine
// rows are not aimed but state the rig's rest rotation (rest_x_degrees).
struct JointCorrespondence {
  const char* canonical;  // canonical joint
  const char* source;     // source joint whose world rotation drives it
  const char* aim;        // a child of `source` the bone points along, or "" (none)
  // The canonical joint the aim is matched with where CanonicalAim has none
  // (the head aims at the right eye); nullptr: CanonicalAim.
  const char* canonical_aim = nullptr;
  // The twist (see above), for an aimed row: the source joint's local axis
  // `twist_axis` ('X', 'Y' or 'Z'; 0: none, the smallest rotation between the
  // aims) is matched with the canonical rest axis `canonical_twist_axis`
  // ('X' the body's left, 'Y' up, 'Z' forward) about the matched aim.
  char twist_axis = 0;
  char canonical_twist_axis = 'Z';
  // Matches the source bone's direction with the canonical PARENT bone's rest
  // direction instead of its own: a straight source limb then gives the
  // canonical joint's rest rotation, as the other conventions do by copying
  // the joint's relative rotation (the daz rest pose bends the forearms 17
  // degrees forward of the upper arms; see retarget.cpp).
  bool aim_along_parent = false;
  // For a row without aim: the source joint's rotation about its own X axis
  // relative to the source joint of the canonical parent when the body
  // stands in the canonical rest pose (degrees; read from the rig's rest
  // frame), so that pose gives the canonical rest rotation. 0: the source's
  // relative rotation is copied as it is.
  double rest_x_degrees = 0;
};
// The correspondence of `convention` (kCanonical: every joint to itself).
const std::vector<JointCorrespondence>& Correspondence(Convention convention);

// True if the correspondence of `convention` drives canonical joint
// `canonical_joint` (kCanonical: every joint); the others stay at rest.
bool DrivesJoint(Convention convention, int canonical_joint);

// The canonical joint (or end site) a canonical joint's bone points at, or
// -1 where it has no single bone (hip, head, eyes, fingers).
int CanonicalAim(int canonical_joint);

// The convention whose joints `armature` has: kCanonical only for exactly
// the canonical hierarchy, else the first whose every source and aim joint
// exists. The error names `source` and the conventions known.
Result<Convention> DetectConvention(const Armature& armature, const std::string& source);

// Retargets `motion` (detected convention) to the canonical armature, every
// frame, frame time kept, lengths in millimetres.
Result<Motion> RetargetToCanonical(const Motion& motion, const std::string& source);

// True if frame 0 is the T-pose cgspeed prepends: the root's rotation
// channels are exactly zero there.
bool StartsWithTPose(const Motion& motion);

// True if frame 0 is a rest pose prepended to the motion, as the iClone
// conversions of some trials have (subject 7's): frame 0 is not a video
// frame but a jump, its channels' summed change to frame 1 (degrees, wrap
// aware, root position left out) more than 5 times that of frame 1 to 2 and
// above 200 degrees. Files whose motion simply starts at frame 0 (most) show
// ratios below 3.
bool StartsWithRestPoseJump(const Motion& motion);

struct CanonicalClip {
  Motion motion;           // canonical armature, millimetres
  Convention convention;   // of the file
  bool tpose_first;        // frame 0 is an added rest pose (StartsWithTPose of a cgspeed BVH file,
                           // StartsWithRestPoseJump of a Character Creator one; never for AMC)
};

// Reads a motion file as canonical motion: a BVH file of any convention, or
// an AMC file (".amc") with the skeleton `asf_path` (default: FindAsfFor).
// Daz files are converted exactly (positions times
// canonical::kMillimetresPerDazUnit), the others retargeted.
Result<CanonicalClip> ReadCanonicalClip(const std::string& path, const std::string& asf_path = "");

// Agreement of two canonical motions of the same trial: the mean distance of
// the evaluation joints (evaluate.h) after a per-frame similarity alignment,
// with candidate frame i compared to reference frame i + offset, for the
// offset in [-max_offset, max_offset] with the lowest mean.
struct Agreement {
  int frames = 0;   // frames compared
  int offset = 0;   // reference frame - candidate frame
  double mean_mm = 0, median_mm = 0, p95_mm = 0, max_mm = 0;  // over frames of the per-frame mean
  std::vector<double> per_joint_mm;  // mean over frames, one per evaluation joint (EvalJointName)
  // Per bone joint (abdomen ... lFoot, the joints whose bones retargeting
  // aims): the median over frames of the angle between the two copies'
  // rotations relative to the parent, degrees. Joint positions miss a twist
  // about a bone, which this shows (and which a network learning the
  // channels would see as a second answer).
  std::vector<std::pair<std::string, double>> local_rotation_degrees;
};
Result<Agreement> CompareCanonicalMotions(const Motion& reference, const Motion& candidate, int max_offset);

}  // namespace mocapnet
