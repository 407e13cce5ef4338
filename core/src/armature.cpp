#include "mocapnet/armature.h"

#include <array>
#include <cstdio>
#include <cstdlib>

namespace mocapnet {

namespace {

constexpr std::array<std::string_view, 6> kChannelNames = {
    "Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};

struct BoneRow {
  const char* name;
  const char* parent;
  Eigen::Vector3d offset;  // millimetres
  bool end_site;
};

// The daz-friendly CMU skeleton (identical in every cgspeed daz file),
// converted to millimetres with canonical::kMillimetresPerDazUnit.
const BoneRow kCanonicalBones[] = {
    {"hip", "", {0, 0, 0}, false},
    {"abdomen", "hip", {0, 206.881, -7.3152}, false},
    {"chest", "abdomen", {0, 117.043, -4.8768}, false},
    {"neck", "chest", {0, 221.894, -21.9456}, false},
    {"head", "neck", {-2.4384, 70.7133, 12.192}, false},
    {"leftEye", "head", {41.4528, 80.4674, 80.4672}, false},
    {"leftEye/End", "leftEye", {10, 0, 0}, true},
    {"rightEye", "head", {-36.576, 80.4674, 80.4672}, false},
    {"rightEye/End", "rightEye", {10, 0, 0}, true},
    {"rCollar", "chest", {-26.8224, 192.634, -48.768}, false},
    {"rShldr", "rCollar", {-87.7824, -19.5073, 14.6304}, false},
    {"rForeArm", "rShldr", {-281.742, -17.115, 4.8768}, false},
    {"rHand", "rForeArm", {-225.879, 7.73209, 70.7136}, false},
    {"rThumb1", "rHand", {-12.192, -4.87915, 34.1376}, false},
    {"rThumb2", "rThumb1", {-33.7035, -5.2449, 34.1376}, false},
    {"rThumb2/End", "rThumb2", {-17.8271, -11.8214, 14.3049}, true},
    {"rIndex1", "rHand", {-77.5947, 9.38293, 56.0832}, false},
    {"rIndex2", "rIndex1", {-25.4057, -8.84171, 15.6538}, false},
    {"rIndex2/End", "rIndex2", {-16.2519, -2.34802, 11.6502}, true},
    {"rMid1", "rHand", {-82.4714, 11.8213, 34.1376}, false},
    {"rMid2", "rMid1", {-31.0165, -5.90103, 10.647}, false},
    {"rMid2/End", "rMid2", {-24.8547, -3.28903, 8.3742}, true},
    {"rRing1", "rHand", {-88.2822, 5.46677, 15.1678}, false},
    {"rRing2", "rRing1", {-26.0934, -8.19778, -0.198488}, false},
    {"rRing2/End", "rRing2", {-23.3842, -2.94052, 1.68128}, true},
    {"rPinky1", "rHand", {-82.7202, -0.477905, -4.584}, false},
    {"rPinky2", "rPinky1", {-18.2734, -6.47385, -7.00984}, false},
    {"rPinky2/End", "rPinky2", {-16.9225, -5.1767, -6.07171}, true},
    {"lCollar", "chest", {26.8224, 192.634, -48.768}, false},
    {"lShldr", "lCollar", {87.7824, -19.5073, 14.6304}, false},
    {"lForeArm", "lShldr", {281.742, -17.115, 4.8768}, false},
    {"lHand", "lForeArm", {225.879, 7.73209, 70.7136}, false},
    {"lThumb1", "lHand", {12.192, -4.87915, 34.1376}, false},
    {"lThumb2", "lThumb1", {33.7035, -5.2449, 34.1376}, false},
    {"lThumb2/End", "lThumb2", {17.8271, -11.8214, 14.3049}, true},
    {"lIndex1", "lHand", {77.5947, 9.38293, 56.0832}, false},
    {"lIndex2", "lIndex1", {25.4057, -8.84171, 15.6538}, false},
    {"lIndex2/End", "lIndex2", {16.2519, -2.34802, 11.6502}, true},
    {"lMid1", "lHand", {82.4714, 11.8213, 34.1376}, false},
    {"lMid2", "lMid1", {31.0165, -5.90103, 10.647}, false},
    {"lMid2/End", "lMid2", {24.8547, -3.28903, 8.3742}, true},
    {"lRing1", "lHand", {88.2822, 5.46677, 15.1678}, false},
    {"lRing2", "lRing1", {26.0934, -8.19778, -0.198488}, false},
    {"lRing2/End", "lRing2", {23.3842, -2.94052, 1.68128}, true},
    {"lPinky1", "lHand", {82.7202, -0.477905, -4.584}, false},
    {"lPinky2", "lPinky1", {18.2734, -6.47385, -7.00984}, false},
    {"lPinky2/End", "lPinky2", {16.9225, -5.1767, -6.07171}, true},
    {"rButtock", "hip", {-87.7824, 43.5084, 12.192}, false},
    {"rThigh", "rButtock", {0, -17.0687, -21.9456}, false},
    {"rShin", "rThigh", {0, -368.199, 7.3152}, false},
    {"rFoot", "rShin", {7.3152, -451.104, -51.2064}, false},
    {"rFoot/End", "rFoot", {-11.221, -36.9964, 121.03}, true},
    {"lButtock", "hip", {87.7824, 43.5084, 12.192}, false},
    {"lThigh", "lButtock", {0, -17.0687, -21.9456}, false},
    {"lShin", "lThigh", {0, -368.199, 7.3152}, false},
    {"lFoot", "lShin", {-7.3152, -451.104, -51.2064}, false},
    {"lFoot/End", "lFoot", {11.221, -36.9964, 121.03}, true},
};

Armature BuildCanonical() {
  using C = ChannelType;
  const std::vector<C> root = {C::kXposition, C::kYposition, C::kZposition,
                               C::kZrotation, C::kYrotation, C::kXrotation};
  const std::vector<C> joint = {C::kZrotation, C::kXrotation, C::kYrotation};
  Armature a;
  for (const BoneRow& row : kCanonicalBones) {
    const int parent = row.parent[0] ? a.FindJoint(row.parent) : -1;
    const std::vector<C> none;
    a.AddJoint(row.name, parent, row.offset,
               row.end_site ? none : (parent < 0 ? root : joint), row.end_site);
  }
  return a;
}

}  // namespace

std::string_view ChannelTypeName(ChannelType type) {
  return kChannelNames[static_cast<int>(type)];
}

bool ParseChannelType(std::string_view name, ChannelType* type) {
  for (size_t i = 0; i < kChannelNames.size(); ++i) {
    if (name == kChannelNames[i]) {
      *type = static_cast<ChannelType>(i);
      return true;
    }
  }
  return false;
}

int Armature::FindJoint(std::string_view name) const {
  for (int i = 0; i < joint_count(); ++i) {
    if (names[i] == name) return i;
  }
  return -1;
}

int Armature::FindChannel(int joint, ChannelType type) const {
  for (int k = 0; k < channel_counts[joint]; ++k) {
    if (channel_types[first_channel[joint] + k] == type) return first_channel[joint] + k;
  }
  return -1;
}

std::string Armature::ChannelName(int channel) const {
  return names[channel_joints[channel]] + " " +
         std::string(ChannelTypeName(channel_types[channel]));
}

int Armature::AddJoint(std::string name, int parent, const Eigen::Vector3d& offset,
                       const std::vector<ChannelType>& channels, bool end_site) {
  const int index = joint_count();
  names.push_back(std::move(name));
  parents.push_back(parent);
  offsets.push_back(offset);
  is_end_site.push_back(end_site);
  first_channel.push_back(channel_count());
  channel_counts.push_back(static_cast<int>(channels.size()));
  for (ChannelType t : channels) {
    channel_types.push_back(t);
    channel_joints.push_back(index);
  }
  return index;
}

const Armature& CanonicalArmature() {
  static const Armature armature = BuildCanonical();
  return armature;
}

namespace canonical {
int Joint(std::string_view name) {
  const int j = CanonicalArmature().FindJoint(name);
  if (j < 0) {
    std::fprintf(stderr, "mocapnet: no canonical joint named '%.*s'\n",
                 static_cast<int>(name.size()), name.data());
    std::abort();
  }
  return j;
}
}  // namespace canonical

}  // namespace mocapnet
