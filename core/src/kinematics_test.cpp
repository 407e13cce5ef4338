#include "mocapnet/kinematics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>

namespace mocapnet {
namespace {

using C = ChannelType;

// A root with three rotation channels in `order` and one child at `offset`.
Armature TwoJoints(const std::array<C, 3>& order, const Eigen::Vector3d& offset) {
  Armature a;
  a.AddJoint("root", -1, Eigen::Vector3d(1, 2, 3),
             {C::kXposition, C::kYposition, C::kZposition, order[0], order[1], order[2]});
  a.AddJoint("child", 0, offset, {C::kZrotation, C::kXrotation, C::kYrotation});
  return a;
}

Eigen::Vector3d ChildAfter(const Armature& a, C axis, double degrees) {
  std::vector<double> row(a.channel_count(), 0.0);
  row[a.FindChannel(0, axis)] = degrees;
  JointTransforms pose;
  ForwardKinematics(a, row.data(), &pose);
  return pose.positions[1] - pose.positions[0];
}

TEST(ForwardKinematics, RestPoseIsTheCumulativeOffsets) {
  Armature a;
  a.AddJoint("root", -1, Eigen::Vector3d(0, 0, 0), {C::kXposition, C::kYposition, C::kZposition});
  a.AddJoint("a", 0, Eigen::Vector3d(1, 2, 3), {C::kZrotation});
  a.AddJoint("b", 1, Eigen::Vector3d(-4, 5, 0.5), {});
  a.AddJoint("b/End", 2, Eigen::Vector3d(0, 0, 7), {}, true);
  std::vector<double> row = {10, 20, 30, 0};
  JointTransforms pose;
  ForwardKinematics(a, row.data(), &pose);
  EXPECT_TRUE(pose.positions[0].isApprox(Eigen::Vector3d(10, 20, 30)));
  EXPECT_TRUE(pose.positions[1].isApprox(Eigen::Vector3d(11, 22, 33)));
  EXPECT_TRUE(pose.positions[2].isApprox(Eigen::Vector3d(7, 27, 33.5)));
  EXPECT_TRUE(pose.positions[3].isApprox(Eigen::Vector3d(7, 27, 40.5)));
}

TEST(ForwardKinematics, NinetyDegreesAboutEachAxisInEveryOrder) {
  std::array<C, 3> order = {C::kXrotation, C::kYrotation, C::kZrotation};
  do {
    const Armature x = TwoJoints(order, Eigen::Vector3d(0, 1, 0));
    EXPECT_TRUE(ChildAfter(x, C::kXrotation, 90).isApprox(Eigen::Vector3d(0, 0, 1), 1e-12));
    const Armature y = TwoJoints(order, Eigen::Vector3d(0, 0, 1));
    EXPECT_TRUE(ChildAfter(y, C::kYrotation, 90).isApprox(Eigen::Vector3d(1, 0, 0), 1e-12));
    const Armature z = TwoJoints(order, Eigen::Vector3d(1, 0, 0));
    EXPECT_TRUE(ChildAfter(z, C::kZrotation, 90).isApprox(Eigen::Vector3d(0, 1, 0), 1e-12));
  } while (std::next_permutation(order.begin(), order.end()));
}

TEST(ForwardKinematics, ChannelsComposeInFileOrder) {
  // ZXY: R = Rz * Rx * Ry, so Rx acts on the offset first.
  const Armature zx = TwoJoints({C::kZrotation, C::kXrotation, C::kYrotation}, Eigen::Vector3d(0, 1, 0));
  const Armature xz = TwoJoints({C::kXrotation, C::kZrotation, C::kYrotation}, Eigen::Vector3d(0, 1, 0));
  std::vector<double> row(zx.channel_count(), 0.0);
  JointTransforms pose;
  row[zx.FindChannel(0, C::kZrotation)] = 90;
  row[zx.FindChannel(0, C::kXrotation)] = 90;
  ForwardKinematics(zx, row.data(), &pose);
  EXPECT_TRUE((pose.positions[1] - pose.positions[0]).isApprox(Eigen::Vector3d(0, 0, 1), 1e-12));
  std::fill(row.begin(), row.end(), 0.0);
  row[xz.FindChannel(0, C::kZrotation)] = 90;
  row[xz.FindChannel(0, C::kXrotation)] = 90;
  ForwardKinematics(xz, row.data(), &pose);
  EXPECT_TRUE((pose.positions[1] - pose.positions[0]).isApprox(Eigen::Vector3d(-1, 0, 0), 1e-12));
}

TEST(ForwardKinematics, ChildRotationsStackOnTheParent) {
  Armature a;
  a.AddJoint("root", -1, Eigen::Vector3d::Zero(), {C::kZrotation});
  a.AddJoint("mid", 0, Eigen::Vector3d(1, 0, 0), {C::kZrotation});
  a.AddJoint("tip", 1, Eigen::Vector3d(1, 0, 0), {}, true);
  std::vector<double> row = {90, 90};
  JointTransforms pose;
  ForwardKinematics(a, row.data(), &pose);
  EXPECT_TRUE(pose.positions[1].isApprox(Eigen::Vector3d(0, 1, 0), 1e-12));
  EXPECT_TRUE(pose.positions[2].isApprox(Eigen::Vector3d(-1, 1, 0), 1e-12));
}

TEST(ForwardKinematics, BatchEqualsSingleFrames) {
  const Armature& a = CanonicalArmature();
  MotionMatrix frames = MotionMatrix::Random(5, a.channel_count()) * 90.0;
  const Eigen::MatrixXd batch = BatchJointPositions(a, frames);
  JointTransforms pose;
  for (int f = 0; f < 5; ++f) {
    ForwardKinematics(a, frames.row(f).data(), &pose);
    for (int j = 0; j < a.joint_count(); ++j) {
      const Eigen::Vector3d from_batch = batch.block<1, 3>(f, 3 * j).transpose();
      EXPECT_TRUE(from_batch.isApprox(pose.positions[j]));
    }
  }
}

TEST(SetLocalRotation, InvertsLocalRotationForEveryOrderIncludingGimbalLock) {
  const std::array<std::array<C, 3>, 6> orders = {{{C::kXrotation, C::kYrotation, C::kZrotation},
                                                   {C::kXrotation, C::kZrotation, C::kYrotation},
                                                   {C::kYrotation, C::kXrotation, C::kZrotation},
                                                   {C::kYrotation, C::kZrotation, C::kXrotation},
                                                   {C::kZrotation, C::kXrotation, C::kYrotation},
                                                   {C::kZrotation, C::kYrotation, C::kXrotation}}};
  const double angles[][3] = {{10, 20, 30}, {-170, 89, 120}, {45, 90, -30}, {0, -90, 60}, {179, -45, -179}};
  for (const auto& order : orders) {
    const Armature a = TwoJoints(order, Eigen::Vector3d(0, 1, 0));
    for (const auto& angle : angles) {
      std::vector<double> row(a.channel_count(), 0.0);
      for (int k = 0; k < 3; ++k) row[3 + k] = angle[k];
      const Eigen::Matrix3d r = LocalRotation(a, 0, row.data());
      std::vector<double> back(a.channel_count(), 0.0);
      ASSERT_TRUE(SetLocalRotation(a, 0, r, back.data()));
      EXPECT_TRUE(LocalRotation(a, 0, back.data()).isApprox(r, 1e-9)) << angle[0] << " " << angle[1] << " " << angle[2];
      EXPECT_LE(std::fabs(back[4]), 90.0 + 1e-9);
      if (std::fabs(angle[1]) < 89) {  // unique away from gimbal lock
        EXPECT_NEAR(back[3], angle[0], 1e-9);
      }
    }
  }
  // A joint without three distinct rotation channels is refused.
  Armature one;
  one.AddJoint("a", -1, Eigen::Vector3d::Zero(), {C::kZrotation});
  double row[1] = {0};
  EXPECT_FALSE(SetLocalRotation(one, 0, Eigen::Matrix3d::Identity(), row));
}

}  // namespace
}  // namespace mocapnet
