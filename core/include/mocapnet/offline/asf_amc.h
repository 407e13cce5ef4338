// ASF/AMC: the Acclaim skeleton (.asf) and motion (.amc) files of the CMU
// motion capture database, read into the project's Armature + Motion.
//
// ASF sections understood: :version, :name, :units (mass, length, angle deg
// or rad), :documentation (skipped), :root (order, axis, position,
// orientation), :bonedata (begin/end blocks with id, name, direction,
// length, axis + its order, dof, limits, bodymass, cofmass) and :hierarchy.
// '#' starts a comment. Limits may be "inf"/"-inf" (unbounded), as the format
// allows; every other number must be finite. Bones may rotate (rx ry rz, any
// subset and order); bone translation and length dofs (tx ty tz l) are
// refused as unsupported.
//
// AMC: optional ":FULLY-SPECIFIED", ":DEGREES" / ":RADIANS" (which override
// the ASF's angle unit), then frames: a line with the frame number (1, 2, ...
// in sequence) followed by one line "<bone> <value per dof>" per bone. In a
// fully specified file every bone with dofs appears in every frame; otherwise
// a bone left out keeps its previous values (zero in the first frame).
//
// Errors are "<source>:<line>: <what was expected>": truncated files, unknown
// or repeated bones, wrong dof counts, non-numbers, NaN/Inf, frames out of
// sequence, bones not attached to the hierarchy, zero frames.
//
// Conversion (AsfArmature, ParseAmc): joint 0 is "root"; every bone becomes
// a joint at the bone's start (its parent bone's end; the root's children
// start at the root), named like the bone, with an end site "<bone>/End" if
// it has no children. Offsets are in the file's length unit (see
// MillimetresPerAsfUnit), in the world frame at rest, where every joint's
// world rotation is the identity, as in a BVH file. The root has channels
// Xposition Yposition Zposition Zrotation Yrotation Xrotation, every bone
// with rotation dofs Zrotation Yrotation Xrotation (degrees), a bone without
// dofs none. A bone's local rotation is C M C^-1, C the rotation of its
// axis, M that of its dof values; a rotation order "XYZ" (axis or dofs
// "rx ry rz") applies X first: M = Rz Ry Rx.
//
// Thread safety: free functions over values; safe to call concurrently.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "mocapnet/bvh.h"
#include "mocapnet/status.h"

namespace mocapnet {

enum class AsfDof : std::uint8_t { kTx, kTy, kTz, kRx, kRy, kRz, kLength };

struct AsfBone {
  int id = 0;
  std::string name;
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();  // unit length (or zero for a zero-length bone)
  double length = 0;                                    // file length unit
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();       // degrees, about the axes of axis_order
  std::string axis_order = "XYZ";                       // applied first to last
  std::vector<AsfDof> dofs;                             // in AMC value order
  std::vector<std::pair<double, double>> limits;        // one per dof if given (degrees for rotations)
  int parent = -1;                                      // index in AsfSkeleton::bones, -1 = the root
  std::vector<int> children;                            // in :hierarchy order
  int line = 0;                                         // where its block begins, for messages
};

struct AsfSkeleton {
  std::string name;
  double mass = 1.0;
  double length = 1.0;  // the :units length value (CMU: 0.45)
  bool degrees = true;  // the :units angle unit
  std::vector<AsfDof> root_order = {AsfDof::kTx, AsfDof::kTy, AsfDof::kTz,
                                    AsfDof::kRx, AsfDof::kRy, AsfDof::kRz};
  std::string root_axis_order = "XYZ";
  Eigen::Vector3d root_position = Eigen::Vector3d::Zero();     // file length unit
  Eigen::Vector3d root_orientation = Eigen::Vector3d::Zero();  // degrees
  std::vector<AsfBone> bones;                                  // in file order
  std::vector<int> root_children;                              // indices in bones

  // Index of the bone called `name`, or -1.
  int FindBone(std::string_view name) const;
};

// AMC files carry no frame rate; the CMU captures are 120 fps.
inline constexpr double kAmcFrameTime = 1.0 / 120.0;

Result<AsfSkeleton> ParseAsf(std::string_view text, const std::string& source);
Result<AsfSkeleton> ReadAsfFile(const std::string& path);

// Millimetres per ASF length unit. The CMU files state "length 0.45": their
// lengths are inches times 0.45, so one unit is 25.4 / 0.45 mm.
double MillimetresPerAsfUnit(const AsfSkeleton& skeleton);

// The armature the skeleton's motion is expressed on (see the file comment).
Armature AsfArmature(const AsfSkeleton& skeleton);

// Parses AMC text for `skeleton`; `source` names it in error messages. The
// motion is on AsfArmature(skeleton), with frame time kAmcFrameTime.
Result<Motion> ParseAmc(std::string_view text, const std::string& source, const AsfSkeleton& skeleton);
Result<Motion> ReadAmcFile(const std::string& amc_path, const std::string& asf_path);

// The skeleton file of an AMC file: "<subject>.asf" in the same folder
// (subject = the AMC name up to its first '_', so 13_29.amc -> 13.asf),
// else the folder's only .asf file. NotFound if there is none or several.
Result<std::string> FindAsfFor(const std::string& amc_path);

}  // namespace mocapnet
