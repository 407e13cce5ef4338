#include "mocapnet/offline/retarget.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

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

}  // namespace
}  // namespace mocapnet
