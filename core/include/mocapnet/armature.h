// Armature: a skeleton as flat arrays, and the canonical output armature.
//
// Joints are stored in depth-first order as they appear in a BVH file, so a
// parent always comes before its children (parents[i] < i, or -1 for a root).
// BVH "End Site" entries are joints too (flagged, with no channels), so
// forward kinematics yields their positions like any other joint's.
//
// A motion row holds channel_count() values; joint j owns the values
// [first_channel[j], first_channel[j] + channel_counts[j]), in the order given
// by channel_types. Rotations are in degrees, positions in the armature's
// length unit (millimetres for the canonical armature).
//
// Thread safety: an Armature is a plain value; CanonicalArmature() is built
// once, thread-safely, and is immutable afterwards.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace mocapnet {

enum class ChannelType : std::uint8_t {
  kXposition,
  kYposition,
  kZposition,
  kXrotation,
  kYrotation,
  kZrotation,
};

// "Xposition", "Zrotation", ...
std::string_view ChannelTypeName(ChannelType type);
// Parses a BVH channel name; returns false if it is not one.
bool ParseChannelType(std::string_view name, ChannelType* type);
inline bool IsRotation(ChannelType t) { return t >= ChannelType::kXrotation; }

struct Armature {
  std::vector<std::string> names;       // end sites are named "<parent>/End"
  std::vector<int> parents;             // -1 for a root
  std::vector<Eigen::Vector3d> offsets; // from the parent, at rest
  std::vector<bool> is_end_site;
  std::vector<int> first_channel;       // index of the joint's first channel in a motion row
  std::vector<int> channel_counts;      // 0 for end sites
  std::vector<ChannelType> channel_types;  // one per motion channel
  std::vector<int> channel_joints;         // owning joint of each motion channel

  int joint_count() const { return static_cast<int>(names.size()); }
  int channel_count() const { return static_cast<int>(channel_types.size()); }
  // Index of the joint called `name`, or -1.
  int FindJoint(std::string_view name) const;
  // Index of joint `joint`'s channel of `type`, or -1 if it has none.
  int FindChannel(int joint, ChannelType type) const;
  // "rShldr Zrotation": a readable name for motion channel `channel`.
  std::string ChannelName(int channel) const;

  // Appends a joint (or end site) and its channels; returns its index.
  int AddJoint(std::string name, int parent, const Eigen::Vector3d& offset,
               const std::vector<ChannelType>& channels, bool end_site = false);
};

// The canonical output armature: the CMU "daz-friendly" 43-joint skeleton
// (plus its 14 end sites), with offsets in millimetres. At zero rotation it
// stands upright along +Y, faces +Z, and its left side (lShldr, lThigh) is at
// +X. The hip has 6 channels (Xposition Yposition Zposition Zrotation
// Yrotation Xrotation), every other joint 3 (Zrotation Xrotation Yrotation).
const Armature& CanonicalArmature();

namespace canonical {
// The one place that states the size of a canonical motion row.
inline constexpr int kChannelCount = 132;
inline constexpr int kJointCount = 43;  // joints with channels, end sites excluded
// The cgspeed daz-friendly BVH files measure lengths in centimetres; the
// canonical armature is their skeleton scaled by this factor to millimetres.
inline constexpr double kMillimetresPerDazUnit = 10.0;
// Index of a canonical joint by name; aborts on an unknown name (for tables
// built at start-up from names in this code base, never from input).
int Joint(std::string_view name);
}  // namespace canonical

}  // namespace mocapnet
