#include "mocapnet/armature.h"

#include <gtest/gtest.h>

#include "mocapnet/kinematics.h"

namespace mocapnet {
namespace {

TEST(CanonicalArmature, HasTheDazJointsAndChannels) {
  const Armature& a = CanonicalArmature();
  EXPECT_EQ(a.channel_count(), canonical::kChannelCount);
  int joints = 0;
  for (int j = 0; j < a.joint_count(); ++j) joints += a.is_end_site[j] ? 0 : 1;
  EXPECT_EQ(joints, canonical::kJointCount);
  EXPECT_EQ(a.names[0], "hip");
  EXPECT_EQ(a.channel_counts[0], 6);
  EXPECT_EQ(a.ChannelName(3), "hip Zrotation");
  EXPECT_EQ(a.ChannelName(5), "hip Xrotation");
  const int shoulder = a.FindJoint("rShldr");
  ASSERT_GE(shoulder, 0);
  EXPECT_EQ(a.channel_types[a.first_channel[shoulder]], ChannelType::kZrotation);
  EXPECT_EQ(a.channel_types[a.first_channel[shoulder] + 1], ChannelType::kXrotation);
  EXPECT_EQ(a.channel_types[a.first_channel[shoulder] + 2], ChannelType::kYrotation);
  for (int j = 1; j < a.joint_count(); ++j) EXPECT_LT(a.parents[j], j);
}

TEST(CanonicalArmature, FacesPlusZWithLeftAtPlusXAndHumanHeight) {
  const Armature& a = CanonicalArmature();
  JointTransforms pose;
  std::vector<double> rest(a.channel_count(), 0.0);
  ForwardKinematics(a, rest.data(), &pose);
  auto at = [&](const char* name) { return pose.positions[a.FindJoint(name)]; };
  EXPECT_GT(at("lShldr").x(), 100.0);
  EXPECT_LT(at("rShldr").x(), -100.0);
  EXPECT_GT(at("lFoot/End").z(), at("lFoot").z() + 50.0);  // toes point forward
  EXPECT_GT(at("leftEye").z(), at("head").z() + 50.0);     // eyes in front
  // The daz centimetres times 10 must give an adult: eyes to the sole.
  const double height = at("leftEye").y() - (at("lFoot/End").y() - 40.0);
  EXPECT_GT(height, 1500.0);
  EXPECT_LT(height, 1900.0);
}

TEST(ChannelType, ParsesEveryName) {
  for (auto name : {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"}) {
    ChannelType t;
    ASSERT_TRUE(ParseChannelType(name, &t));
    EXPECT_EQ(ChannelTypeName(t), name);
  }
  ChannelType t;
  EXPECT_FALSE(ParseChannelType("Wrotation", &t));
}

}  // namespace
}  // namespace mocapnet
