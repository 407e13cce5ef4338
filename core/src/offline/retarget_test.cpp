#include "mocapnet/offline/retarget.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <tuple>

#include "mocapnet/keypoints.h"
#include "mocapnet/kinematics.h"
#include "mocapnet/offline/asf_amc.h"

namespace mocapnet {
namespace {

namespace fs = std::filesystem;

// Debian's assimp-testmodels: cgspeed Motionbuilder-friendly CMU 01_01, with
// its added T-pose frame 0.
const char* kMotionBuilderClip = "/usr/share/assimp/models/BVH/01_01.bvh";

double AngleDegrees(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;
}

Eigen::Vector3d Bone(const JointTransforms& pose, int from, int to) {
  return pose.positions[to] - pose.positions[from];
}

TEST(Retarget, TheCanonicalArmatureRetargetsToItself) {
  Motion m;
  m.armature = CanonicalArmature();
  m.frames = MotionMatrix::Zero(3, canonical::kChannelCount);
  for (int f = 0; f < 3; ++f) {
    for (int c = 0; c < canonical::kChannelCount; ++c) {
      // Angles within +-60 degrees, so their Euler triple is unique.
      m.frames(f, c) = IsRotation(m.armature.channel_types[c]) ? 60.0 * std::sin(1.7 * c + f) : 100.0 * (c + 1) * (f + 1);
    }
  }
  Result<Motion> out = RetargetToCanonical(m, "self");
  ASSERT_TRUE(out.ok()) << out.status().ToString();
  ASSERT_EQ(out->frame_count(), 3);
  for (int f = 0; f < 3; ++f) {
    for (int c = 0; c < canonical::kChannelCount; ++c) {
      EXPECT_NEAR(out->frames(f, c), m.frames(f, c), 1e-6) << "frame " << f << " " << m.armature.ChannelName(c);
    }
  }
}

// A CMU-style ASF written by the test: the CMU bone names, simplified
// directions, every axis frame the identity except the femurs' (turned 20
// degrees about Z, along their splayed rest direction, as in the CMU files).
std::string CmuStyleAsf() {
  struct BoneRow {
    const char* name;
    const char* direction;
    double length;
    const char* axis;
    const char* dofs;
  };
  const BoneRow bones[] = {
      {"lhipjoint", "0.6 -0.7 0.3", 2.4, "0 0 0", ""},      {"lfemur", "0.34202 -0.939693 0", 7.2, "0 0 20", "rx ry rz"},
      {"ltibia", "0.34202 -0.939693 0", 7.5, "0 0 20", "rx"}, {"lfoot", "0 -0.2 1", 2.4, "0 0 0", "rx rz"},
      {"ltoes", "0 0 1", 1.2, "0 0 0", "rx"},               {"rhipjoint", "-0.6 -0.7 0.3", 2.4, "0 0 0", ""},
      {"rfemur", "-0.34202 -0.939693 0", 7.2, "0 0 -20", "rx ry rz"},
      {"rtibia", "-0.34202 -0.939693 0", 7.5, "0 0 -20", "rx"},
      {"rfoot", "0 -0.2 1", 2.4, "0 0 0", "rx rz"},         {"rtoes", "0 0 1", 1.2, "0 0 0", "rx"},
      {"lowerback", "0 1 0", 2, "0 0 0", "rx ry rz"},       {"upperback", "0 1 0", 2, "0 0 0", "rx ry rz"},
      {"thorax", "0 1 0", 2, "0 0 0", "rx ry rz"},          {"lowerneck", "0 1 0", 1.75, "0 0 0", "rx ry rz"},
      {"upperneck", "0 1 0", 1.75, "0 0 0", "rx ry rz"},    {"head", "0 1 0", 1.75, "0 0 0", "rx ry rz"},
      {"lclavicle", "0.94 0.34 0", 3.6, "0 0 0", "ry rz"},  {"lhumerus", "1 0 0", 5, "0 0 0", "rx ry rz"},
      {"lradius", "1 0 0", 3.5, "0 0 0", "rz"},             {"lwrist", "1 0 0", 1.7, "0 0 0", "ry"},
      {"lhand", "1 0 0", 0.7, "0 0 0", "rx rz"},            {"lfingers", "1 0 0", 0.6, "0 0 0", "rx"},
      {"rclavicle", "-0.94 0.34 0", 3.6, "0 0 0", "ry rz"}, {"rhumerus", "-1 0 0", 5, "0 0 0", "rx ry rz"},
      {"rradius", "-1 0 0", 3.5, "0 0 0", "rz"},            {"rwrist", "-1 0 0", 1.7, "0 0 0", "ry"},
      {"rhand", "-1 0 0", 0.7, "0 0 0", "rx rz"},           {"rfingers", "-1 0 0", 0.6, "0 0 0", "rx"},
  };
  std::string asf = ":version 1.10\n:name VICON\n:units\n  mass 1.0\n  length 0.45\n  angle deg\n"
                    ":root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n:bonedata\n";
  int id = 1;
  for (const BoneRow& b : bones) {
    asf += "  begin\n    id " + std::to_string(id++) + "\n    name " + b.name + "\n    direction " + b.direction +
           "\n    length " + std::to_string(b.length) + "\n    axis " + b.axis + " XYZ\n";
    if (b.dofs[0]) asf += std::string("    dof ") + b.dofs + "\n";
    asf += "  end\n";
  }
  asf += ":hierarchy\n  begin\n    root lhipjoint rhipjoint lowerback\n    lhipjoint lfemur\n    lfemur ltibia\n"
         "    ltibia lfoot\n    lfoot ltoes\n    rhipjoint rfemur\n    rfemur rtibia\n    rtibia rfoot\n"
         "    rfoot rtoes\n    lowerback upperback\n    upperback thorax\n    thorax lowerneck lclavicle rclavicle\n"
         "    lowerneck upperneck\n    upperneck head\n    lclavicle lhumerus\n    lhumerus lradius\n"
         "    lradius lwrist\n    lwrist lhand\n    lhand lfingers\n    rclavicle rhumerus\n    rhumerus rradius\n"
         "    rradius rwrist\n    rwrist rhand\n    rhand rfingers\n  end\n";
  return asf;
}

TEST(Retarget, KnownAsfRotationsGiveKnownCanonicalBoneDirections) {
  Result<AsfSkeleton> skeleton = ParseAsf(CmuStyleAsf(), "cmu-style.asf");
  ASSERT_TRUE(skeleton.ok()) << skeleton.status().ToString();
  // Frame 1: the left thigh raised forward (rx = -90 about its axis frame's
  // X, turned 20 degrees about Z: the bone turns from splayed-down to +Z),
  // the left upper arm lowered (rz = -90: +X to -Y) with the forearm bent
  // back to +X (rz = +90 relative), the right arm untouched (along -X).
  // Frame 2: the same pose with the root turned 90 degrees about Y, which
  // turns every direction by Ry(90): +X -> -Z, +Z -> +X.
  std::string amc = ":FULLY-SPECIFIED\n:DEGREES\n";
  for (int frame = 1; frame <= 2; ++frame) {
    amc += std::to_string(frame) + "\nroot 0 17 0 0 " + (frame == 1 ? "0" : "90") + " 0\n";
    for (const AsfBone& b : skeleton->bones) {
      if (b.dofs.empty()) continue;
      amc += b.name;
      for (size_t k = 0; k < b.dofs.size(); ++k) {
        double v = 0;
        if (b.name == "lfemur" && k == 0) v = -90;
        if (b.name == "lhumerus" && k == 2) v = -90;
        if (b.name == "lradius") v = 90;
        amc += ' ';
        amc += std::to_string(v);
      }
      amc += "\n";
    }
  }
  Result<Motion> motion = ParseAmc(amc, "known.amc", *skeleton);
  ASSERT_TRUE(motion.ok()) << motion.status().ToString();
  Result<Convention> convention = DetectConvention(motion->armature, "known.amc");
  ASSERT_TRUE(convention.ok()) << convention.status().ToString();
  EXPECT_EQ(*convention, Convention::kAsfAmc);
  Result<Motion> out = RetargetToCanonical(*motion, "known.amc");
  ASSERT_TRUE(out.ok()) << out.status().ToString();
  const Eigen::Matrix3d turn = AxisRotation(ChannelType::kYrotation, 90);
  const std::pair<const char*, Eigen::Vector3d> expected[] = {
      {"lThigh", Eigen::Vector3d(0, 0, 1)},  {"lShldr", Eigen::Vector3d(0, -1, 0)},
      {"rShldr", Eigen::Vector3d(-1, 0, 0)}, {"rShin", Eigen::Vector3d(-0.34202, -0.939693, 0)},
      {"abdomen", Eigen::Vector3d(0, 1, 0)},
  };
  const Armature& c = CanonicalArmature();
  JointTransforms pose;
  for (int f = 0; f < 2; ++f) {
    const double* row = out->frames.row(f).data();
    ForwardKinematics(c, row, &pose);
    for (const auto& [joint, direction] : expected) {
      const int j = canonical::Joint(joint);
      const Eigen::Vector3d want = f == 0 ? direction : Eigen::Vector3d(turn * direction);
      EXPECT_LT(AngleDegrees(Bone(pose, j, CanonicalAim(j)), want), 0.01) << joint << " frame " << f + 1;
    }
    // The elbows keep the source's rotation relative to the upper arm: 90
    // degrees on the left, none on the right.
    EXPECT_NEAR(Eigen::AngleAxisd(LocalRotation(c, canonical::Joint("lForeArm"), row)).angle() * 180 / M_PI, 90, 1e-6);
    EXPECT_NEAR(Eigen::AngleAxisd(LocalRotation(c, canonical::Joint("rForeArm"), row)).angle(), 0, 1e-9);
  }
}

TEST(Retarget, MotionBuilderClipKeepsBoneDirectionsFeetAndHeight) {
  Result<Motion> source = ReadBvhFile(kMotionBuilderClip);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  EXPECT_TRUE(StartsWithTPose(*source));
  Result<Convention> convention = DetectConvention(source->armature, kMotionBuilderClip);
  ASSERT_TRUE(convention.ok());
  EXPECT_EQ(*convention, Convention::kCgspeedMotionBuilder);
  Result<Motion> out = RetargetToCanonical(*source, kMotionBuilderClip);
  ASSERT_TRUE(out.ok()) << out.status().ToString();
  ASSERT_EQ(out->frame_count(), source->frame_count());
  const Armature& a = source->armature;
  const Armature& c = CanonicalArmature();
  std::map<int, int> source_of;  // canonical joint -> its source joint
  for (const JointCorrespondence& e : Correspondence(Convention::kCgspeedMotionBuilder)) {
    source_of[canonical::Joint(e.canonical)] = a.FindJoint(e.source);
  }
  JointTransforms from, to;
  double worst_angle = 0, worst_relative = 0, lowest_foot = 1e9;
  std::vector<double> heights;
  for (int f = 1; f < source->frame_count(); f += 10) {
    ForwardKinematics(a, source->frames.row(f).data(), &from);
    ForwardKinematics(c, out->frames.row(f).data(), &to);
    for (const JointCorrespondence& e : Correspondence(Convention::kCgspeedMotionBuilder)) {
      const int j = canonical::Joint(e.canonical), s = a.FindJoint(e.source);
      if (e.aim[0]) {  // a matched bone points along the source bone
        worst_angle = std::max(worst_angle, AngleDegrees(Bone(to, j, CanonicalAim(j)), Bone(from, s, a.FindJoint(e.aim))));
      } else if (j > 0) {  // any other driven joint turns from its parent by the source's angle
        const int s_parent = source_of.at(c.parents[j]);
        const Eigen::Matrix3d source_local = from.rotations[s_parent].transpose() * from.rotations[s];
        const Eigen::Matrix3d canonical_local = to.rotations[c.parents[j]].transpose() * to.rotations[j];
        worst_relative = std::max(worst_relative, std::fabs(Eigen::AngleAxisd(source_local).angle() -
                                                            Eigen::AngleAxisd(canonical_local).angle()));
      }
    }
    const double foot = std::min(to.positions[c.FindJoint("lFoot/End")].y(), to.positions[c.FindJoint("rFoot/End")].y());
    lowest_foot = std::min(lowest_foot, foot);
    heights.push_back(to.positions[canonical::Joint("head")].y() - foot);
  }
  EXPECT_LT(worst_angle, 0.01);
  EXPECT_LT(worst_relative, 1e-6);
  // 01_01 starts standing on the floor (y = 0): the lower toe tip's lowest
  // point is within a few centimetres of it.
  EXPECT_GT(lowest_foot, -60);
  EXPECT_LT(lowest_foot, 60);
  std::sort(heights.begin(), heights.end());
  // The head joint (the top of the neck) above the lower toe: the canonical
  // armature stands 1447 mm tall so, walking and climbing, a little less.
  EXPECT_GT(heights[heights.size() / 2], 1350);
  EXPECT_LT(heights[heights.size() / 2], 1550);
}

// The 3dsMax-friendly skeleton is the Motionbuilder one under other names:
// renaming a Motionbuilder clip's joints must give the same canonical motion.
TEST(Retarget, ThreeDsMaxNamesMapToTheSameJoints) {
  Result<Motion> mb = ReadBvhFile(kMotionBuilderClip);
  ASSERT_TRUE(mb.ok());
  const std::map<std::string, std::string> names = {
      {"LeftUpLeg", "LeftHip"},       {"LeftLeg", "LeftKnee"},          {"LeftFoot", "LeftAnkle"},
      {"LeftToeBase", "LeftToe"},     {"RightUpLeg", "RightHip"},       {"RightLeg", "RightKnee"},
      {"RightFoot", "RightAnkle"},    {"RightToeBase", "RightToe"},     {"LowerBack", "lowerback"},
      {"Spine", "Chest"},             {"Spine1", "Chest2"},             {"Neck", "lowerneck"},
      {"Neck1", "Neck"},              {"LeftShoulder", "LeftCollar"},   {"LeftArm", "LeftShoulder"},
      {"LeftForeArm", "LeftElbow"},   {"LeftHand", "LeftWrist"},        {"LeftFingerBase", "lhand"},
      {"RightShoulder", "RightCollar"}, {"RightArm", "RightShoulder"},  {"RightForeArm", "RightElbow"},
      {"RightHand", "RightWrist"},    {"RightFingerBase", "rhand"},
  };
  Motion max = *mb;
  for (std::string& n : max.armature.names) {
    if (auto it = names.find(n); it != names.end()) n = it->second;
  }
  max.frames = MotionMatrix(max.frames.topRows(50));
  Result<Convention> convention = DetectConvention(max.armature, "renamed");
  ASSERT_TRUE(convention.ok());
  EXPECT_EQ(*convention, Convention::kCgspeed3dsMax);
  mb->frames = MotionMatrix(mb->frames.topRows(50));
  Result<Motion> a = RetargetToCanonical(*mb, "mb"), b = RetargetToCanonical(max, "max");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_LT((a->frames - b->frames).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Retarget, ReadsAnyConventionAndRefusesUnknownSkeletons) {
  Result<CanonicalClip> clip = ReadCanonicalClip(kMotionBuilderClip);
  ASSERT_TRUE(clip.ok()) << clip.status().ToString();
  EXPECT_EQ(clip->convention, Convention::kCgspeedMotionBuilder);
  EXPECT_TRUE(clip->tpose_first);
  EXPECT_EQ(clip->motion.armature.channel_count(), canonical::kChannelCount);
  // The same motion compared with itself agrees exactly, at offset 0; shifted
  // by two frames it is found at offset 2.
  Motion head = clip->motion;
  head.frames = MotionMatrix(clip->motion.frames.middleRows(1, 200));
  Motion shifted = clip->motion;
  shifted.frames = MotionMatrix(clip->motion.frames.middleRows(3, 200));
  Result<Agreement> same = CompareCanonicalMotions(head, head, 3);
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same->offset, 0);
  EXPECT_LT(same->max_mm, 1e-6);
  Result<Agreement> off = CompareCanonicalMotions(head, shifted, 3);
  ASSERT_TRUE(off.ok());
  EXPECT_EQ(off->offset, 2);
  EXPECT_EQ(off->frames, 198);
  EXPECT_LT(off->max_mm, 1e-6);
  for (const auto& [joint, degrees] : off->local_rotation_degrees) EXPECT_LT(degrees, 1e-6) << joint;
  // A thigh twisted about its own bone moves no evaluation joint but its
  // rotation: the rotation column is where it shows.
  Motion twisted = head;
  const Armature& can = CanonicalArmature();
  const int thigh = canonical::Joint("rThigh");
  const Eigen::Vector3d bone = (can.offsets[canonical::Joint("rShin")]).normalized();
  for (int f = 0; f < twisted.frame_count(); ++f) {
    double* row = twisted.frames.row(f).data();
    const Eigen::Matrix3d r = LocalRotation(can, thigh, row) * Eigen::AngleAxisd(M_PI / 6, bone).toRotationMatrix();
    ASSERT_TRUE(SetLocalRotation(can, thigh, r, row));
    // The shin keeps its world orientation, so only the thigh's twist differs.
    const int shin = canonical::Joint("rShin");
    const Eigen::Matrix3d s = Eigen::AngleAxisd(-M_PI / 6, bone).toRotationMatrix() * LocalRotation(can, shin, row);
    ASSERT_TRUE(SetLocalRotation(can, shin, s, row));
  }
  Result<Agreement> twist = CompareCanonicalMotions(head, twisted, 0);
  ASSERT_TRUE(twist.ok());
  EXPECT_LT(twist->max_mm, 1e-3);
  for (const auto& [joint, degrees] : twist->local_rotation_degrees) {
    if (joint == "rThigh") {
      EXPECT_NEAR(degrees, 30, 1e-3);
    } else if (joint != "rShin") {
      EXPECT_LT(degrees, 1e-6) << joint;
    }
  }

  // A skeleton of no CMU convention: the canonical one with a joint renamed
  // matches none.
  Armature renamed = CanonicalArmature();
  renamed.names[canonical::Joint("abdomen")] = "belly";
  Result<Convention> other = DetectConvention(renamed, "renamed.bvh");
  ASSERT_FALSE(other.ok());
  EXPECT_NE(other.status().message().find("renamed.bvh"), std::string::npos);
  EXPECT_NE(other.status().message().find("no known skeleton convention"), std::string::npos);

  // An AMC file finds its skeleton beside it.
  const fs::path dir = fs::temp_directory_path() / "mocapnet_retarget_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "77.asf") << CmuStyleAsf();
  Result<CanonicalClip> missing = ReadCanonicalClip((dir / "nothing.amc").string());
  EXPECT_FALSE(missing.ok());
  // An AMC frame 1 at zero root rotation is motion: AMC files have no added T-pose.
  std::ofstream(dir / "77_01.amc") << "1\nroot 0 17 0 0 0 0\n2\nroot 0 17 1 0 0 0\n";
  Result<CanonicalClip> from_amc = ReadCanonicalClip((dir / "77_01.amc").string());
  ASSERT_TRUE(from_amc.ok()) << from_amc.status().ToString();
  EXPECT_EQ(from_amc->convention, Convention::kAsfAmc);
  EXPECT_EQ(from_amc->motion.frame_count(), 2);
  EXPECT_FALSE(from_amc->tpose_first);
  fs::remove_all(dir);
}

// A skeleton in the Character Creator convention, made from the canonical
// one as the iClone rig is (retarget.cpp): with the body in the canonical
// rest pose, the hip's frame is the canonical one, the spine's are turned
// about X by the rest rotations the correspondence states, and every other
// joint with a canonical counterpart has its local Y along its bone and its
// local Z forward (the feet, whose bone points forward: Z up), so
// the zero pose is contorted and the smallest rotation between the bone
// directions would twist the legs about their bones. Joints CC has and the
// canonical armature has not (pelvis, waist, neck twist, facial bone, eyes,
// toes, clavicles, finger bases) ride rigidly on their parent with an
// arbitrary constant rotation. The forearms are straight at the CC rest
// (the daz rest bends them 17 degrees; see aim_along_parent).
struct CcJoint {
  std::string name, parent;  // parent "": the root
  std::string canonical;     // the canonical joint it moves with (its rest position), or ""
  std::string at;            // rest position: this canonical joint's (when `canonical` is "")
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();  // added to that rest position, mm
};

std::vector<CcJoint> CcSkeleton() {
  const Armature& can = CanonicalArmature();
  const Eigen::Vector3d abdomen = can.offsets[can.FindJoint("abdomen")], head = can.offsets[can.FindJoint("head")];
  std::vector<CcJoint> out = {
      {"RL_BoneRoot", "", "", "hip", {0, -900, 0}},
      {"CC_Base_Hip", "RL_BoneRoot", "hip", ""},
      {"CC_Base_Pelvis", "CC_Base_Hip", "", "hip"},
      {"CC_Base_Waist", "CC_Base_Hip", "", "hip", 0.4 * abdomen},
      {"CC_Base_Spine01", "CC_Base_Waist", "abdomen", ""},
      {"CC_Base_Spine02", "CC_Base_Spine01", "chest", ""},
      {"CC_Base_NeckTwist01", "CC_Base_Spine02", "neck", ""},
      {"CC_Base_NeckTwist02", "CC_Base_NeckTwist01", "", "neck", 0.5 * head},
      {"CC_Base_Head", "CC_Base_NeckTwist02", "head", ""},
      {"CC_Base_FacialBone", "CC_Base_Head", "", "head", {0, 40, 40}},
      {"CC_Base_R_Eye", "CC_Base_FacialBone", "", "rightEye"},
      {"CC_Base_L_Eye", "CC_Base_FacialBone", "", "leftEye"},
  };
  for (const std::string side : {"R", "L"}) {
    const std::string c = side == "R" ? "r" : "l", cc = "CC_Base_" + side + "_";
    out.push_back({cc + "Thigh", "CC_Base_Pelvis", c + "Thigh", ""});
    out.push_back({cc + "Calf", cc + "Thigh", c + "Shin", ""});
    out.push_back({cc + "Foot", cc + "Calf", c + "Foot", ""});
    out.push_back({cc + "ToeBase", cc + "Foot", "", c + "Foot/End"});
    out.push_back({cc + "Clavicle", "CC_Base_Spine02", "", c + "Collar"});
    out.push_back({cc + "Upperarm", cc + "Clavicle", c + "Shldr", ""});
    out.push_back({cc + "Forearm", cc + "Upperarm", c + "ForeArm", ""});
    out.push_back({cc + "Hand", cc + "Forearm", c + "Hand", ""});
    for (const char* finger : {"Mid1", "Index1", "Pinky1"}) out.push_back({cc + finger, cc + "Hand", "", c + finger});
  }
  return out;
}

// An arbitrary fixed rotation per joint, different for every joint.
Eigen::Matrix3d ArbitraryRotation(int joint) {
  return AxisRotation(ChannelType::kZrotation, 37.0 * joint + 11) * AxisRotation(ChannelType::kYrotation, 71.0 * joint) *
         AxisRotation(ChannelType::kXrotation, 23.0 * joint - 50);
}

// The rest rotation the Character Creator correspondence states for a
// canonical joint's source, relative to its canonical parent's source.
double RestXDegrees(const std::string& canonical_joint) {
  for (const JointCorrespondence& c : Correspondence(Convention::kCharacterCreator)) {
    if (canonical_joint == c.canonical) return c.rest_x_degrees;
  }
  return 0;
}

// The CC rig's frame for a bone along `bone` (canonical rest world): Y along
// it, Z the canonical axis `forward` made perpendicular to it.
Eigen::Matrix3d RigFrame(const Eigen::Vector3d& bone, const Eigen::Vector3d& forward) {
  const Eigen::Vector3d y = bone.normalized(), z = (forward - forward.dot(y) * y).normalized();
  Eigen::Matrix3d r;
  r << y.cross(z), y, z;
  return r;
}

// `joints` in depth-first order, as a BVH file lists them.
std::vector<CcJoint> DepthFirst(const std::vector<CcJoint>& joints, const std::string& parent = "") {
  std::vector<CcJoint> out;
  for (const CcJoint& j : joints) {
    if (j.parent != parent) continue;
    out.push_back(j);
    for (const CcJoint& below : DepthFirst(joints, j.name)) out.push_back(below);
  }
  return out;
}

// The canonical motion `rows` on the CC-style skeleton: every driven joint
// turned as the canonical one is, the root on the ground below the hip.
Motion ToCcConvention(const MotionMatrix& rows) {
  const Armature& can = CanonicalArmature();
  const std::vector<CcJoint> spec = DepthFirst(CcSkeleton());
  JointTransforms rest;
  ForwardKinematics(can, std::vector<double>(can.channel_count(), 0.0).data(), &rest);
  // Rest positions, the forearms straightened (the hands and fingers moved
  // along with the hand).
  std::vector<Eigen::Vector3d> at;
  Motion out;
  Armature& a = out.armature;
  for (const CcJoint& j : spec) {
    at.push_back(rest.positions[can.FindJoint(j.canonical.empty() ? j.at : j.canonical)] + j.shift);
    a.AddJoint(j.name, j.parent.empty() ? -1 : a.FindJoint(j.parent), Eigen::Vector3d::Zero(), {});
  }
  for (const char* side : {"R", "L"}) {
    const std::string cc = std::string("CC_Base_") + side + "_";
    const Eigen::Vector3d shoulder = at[a.FindJoint(cc + "Upperarm")], elbow = at[a.FindJoint(cc + "Forearm")];
    const int hand = a.FindJoint(cc + "Hand");
    const Eigen::Vector3d shift = elbow + (elbow - shoulder).normalized() * (at[hand] - elbow).norm() - at[hand];
    for (int j = hand; j < a.joint_count(); ++j) {
      if (j == hand || a.parents[j] == hand) at[j] += shift;
    }
  }
  // Each joint's world rotation when the canonical armature is at rest.
  std::vector<Eigen::Matrix3d> bind;
  std::vector<int> canonical;  // per CC joint, its canonical joint or -1
  for (int j = 0; j < a.joint_count(); ++j) {
    const std::string& name = a.names[j];
    canonical.push_back(spec[j].canonical.empty() ? -1 : can.FindJoint(spec[j].canonical));
    const std::vector<int> children = [&] {
      std::vector<int> c;
      for (int k = j + 1; k < a.joint_count(); ++k) {
        if (a.parents[k] == j) c.push_back(k);
      }
      return c;
    }();
    if (j == 0) {
      bind.push_back(AxisRotation(ChannelType::kXrotation, -90));
    } else if (canonical[j] < 0) {
      bind.push_back(bind[a.parents[j]] * ArbitraryRotation(j));
    } else if (name == "CC_Base_Hip") {
      bind.push_back(Eigen::Matrix3d::Identity());
    } else if (name == "CC_Base_Spine01" || name == "CC_Base_Spine02") {
      const Eigen::Matrix3d below = name == "CC_Base_Spine01" ? bind[a.FindJoint("CC_Base_Hip")]
                                                              : bind[a.FindJoint("CC_Base_Spine01")];
      bind.push_back(below * AxisRotation(ChannelType::kXrotation, RestXDegrees(can.names[canonical[j]])));
    } else {
      // The bone: to the child the retargeting aims at (the first child; the
      // head's: its facial bone's right eye; the hand's: Mid1).
      const int child = name == "CC_Base_Head" ? a.FindJoint("CC_Base_R_Eye") : children.front();
      const bool foot = name.ends_with("_Foot");
      bind.push_back(RigFrame(at[child] - at[j], foot ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ()));
    }
  }
  // The hierarchy: offsets in the parent's frame at that rest.
  Armature built;
  for (int j = 0; j < a.joint_count(); ++j) {
    const int parent = a.parents[j];
    std::vector<ChannelType> channels = {ChannelType::kZrotation, ChannelType::kYrotation, ChannelType::kXrotation};
    if (parent < 0) channels.insert(channels.begin(), {ChannelType::kXposition, ChannelType::kYposition, ChannelType::kZposition});
    built.AddJoint(a.names[j], parent,
                   parent < 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(bind[parent].transpose() * (at[j] - at[parent])),
                   channels);
  }
  out.armature = built;
  out.frame_time = 1.0 / 60;
  out.frames = MotionMatrix::Zero(rows.rows(), built.channel_count());
  JointTransforms pose;
  std::vector<Eigen::Matrix3d> world(built.joint_count());
  for (int f = 0; f < rows.rows(); ++f) {
    ForwardKinematics(can, rows.row(f).data(), &pose);
    double* row = out.frames.row(f).data();
    for (int j = 0; j < built.joint_count(); ++j) {
      const int parent = built.parents[j];
      world[j] = canonical[j] >= 0 ? Eigen::Matrix3d(pose.rotations[canonical[j]] * bind[j])
                                   : (parent < 0 ? bind[j] : Eigen::Matrix3d(world[parent] * bind[parent].transpose() * bind[j]));
      SetLocalRotation(built, j, parent < 0 ? world[j] : Eigen::Matrix3d(world[parent].transpose() * world[j]), row);
    }
    // The root (on the ground below the hip) moves with the hip.
    const Eigen::Vector3d root = pose.positions[0] - world[0] * built.offsets[1];
    for (int k = 0; k < 3; ++k) row[built.first_channel[0] + k] = root[k];
  }
  return out;
}

TEST(Retarget, CharacterCreatorChannelsAreTheCanonicalOnesTwistsAboutTheBonesIncluded) {
  const Armature& can = CanonicalArmature();
  MotionMatrix rows = MotionMatrix::Zero(12, can.channel_count());
  auto channel = [&](const char* joint, ChannelType axis) { return can.FindChannel(canonical::Joint(joint), axis); };
  for (int f = 0; f < rows.rows(); ++f) {
    const double t = f / 11.0;
    rows(f, can.FindChannel(0, ChannelType::kXposition)) = 300 * t;
    rows(f, can.FindChannel(0, ChannelType::kYposition)) = 950;
    rows(f, can.FindChannel(0, ChannelType::kYrotation)) = 170 * t;
    rows(f, channel("abdomen", ChannelType::kXrotation)) = 20 * t;
    rows(f, channel("chest", ChannelType::kYrotation)) = 20 * t;
    rows(f, channel("head", ChannelType::kXrotation)) = 25 * t;
    // Twists about the bones, which move no joint: the thigh (along -Y), the
    // upper arm (along -X), the shin.
    rows(f, channel("rThigh", ChannelType::kYrotation)) = 40 * t;
    rows(f, channel("rThigh", ChannelType::kXrotation)) = -50 * t;
    rows(f, channel("lShldr", ChannelType::kXrotation)) = 45 * t;
    rows(f, channel("lShin", ChannelType::kYrotation)) = -30 * t;
    rows(f, channel("rShldr", ChannelType::kYrotation)) = 50 * t;
    rows(f, channel("lForeArm", ChannelType::kYrotation)) = -70 * t;
    rows(f, channel("rHand", ChannelType::kZrotation)) = 40 * t;
    rows(f, channel("lThigh", ChannelType::kZrotation)) = -45 * t;
    rows(f, channel("lShin", ChannelType::kXrotation)) = 60 * t;
    rows(f, channel("rFoot", ChannelType::kYrotation)) = 30 * t;
    rows(f, channel("lFoot", ChannelType::kXrotation)) = -25 * t;
  }
  // Through a BVH file, as the iClone trials are read.
  const fs::path dir = fs::temp_directory_path() / "mocapnet_retarget_cc_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "cc.bvh").string();
  ASSERT_TRUE(WriteBvhFile(path, ToCcConvention(rows)).ok());
  Result<CanonicalClip> clip = ReadCanonicalClip(path);
  fs::remove_all(dir);
  ASSERT_TRUE(clip.ok()) << clip.status().message();
  EXPECT_EQ(clip->convention, Convention::kCharacterCreator);
  EXPECT_FALSE(clip->tpose_first);
  ASSERT_EQ(clip->motion.frame_count(), rows.rows());
  double worst_degrees = 0, worst_mm = 0;
  std::string worst_joint;
  for (int f = 0; f < rows.rows(); ++f) {
    const double* want = rows.row(f).data();
    const double* have = clip->motion.frames.row(f).data();
    for (int j = 0; j < can.joint_count(); ++j) {
      if (can.is_end_site[j]) continue;
      const double degrees =
          Eigen::AngleAxisd(LocalRotation(can, j, want).transpose() * LocalRotation(can, j, have)).angle() * 180 / M_PI;
      if (degrees > worst_degrees) worst_degrees = degrees, worst_joint = can.names[j];
    }
    for (int k = 0; k < 3; ++k) {
      const int c = can.FindChannel(0, static_cast<ChannelType>(k));
      worst_mm = std::max(worst_mm, std::fabs(want[c] - have[c]));
    }
  }
  EXPECT_LT(worst_degrees, 0.01) << worst_joint;
  EXPECT_LT(worst_mm, 0.1);
}

TEST(Retarget, ARestPoseJumpAtFrameZeroIsDetected) {
  Motion m;
  m.armature = CanonicalArmature();
  m.frames = MotionMatrix::Zero(4, m.armature.channel_count());
  for (int f = 1; f < 4; ++f) m.frames.row(f).setConstant(40 + f);  // every rotation channel jumps 41 deg, then 1
  for (int c = 0; c < 3; ++c) m.frames.col(m.armature.FindChannel(0, static_cast<ChannelType>(c))).setZero();
  EXPECT_TRUE(StartsWithRestPoseJump(m));
  m.frames.row(0).setConstant(40);  // motion from the start
  for (int c = 0; c < 3; ++c) m.frames(0, m.armature.FindChannel(0, static_cast<ChannelType>(c))) = 0;
  EXPECT_FALSE(StartsWithRestPoseJump(m));
  m.frames.row(0).setConstant(40 + 1 - 360);  // wraps are no jump
  EXPECT_FALSE(StartsWithRestPoseJump(m));
}

}  // namespace
}  // namespace mocapnet
