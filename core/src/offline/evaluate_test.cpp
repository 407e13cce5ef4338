#include "mocapnet/offline/evaluate.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "mocapnet/offline/procedural.h"

namespace mocapnet {
namespace {

Eigen::Matrix<double, 3, kEvalJointCount> JointsOf(const Motion& m, int frame) {
  JointTransforms pose;
  ForwardKinematics(m.armature, m.frames.row(frame).data(), &pose);
  return EvalJointPositions(pose);
}

TEST(Evaluate, ProcrustesIgnoresSimilarityTransforms) {
  const Motion walk = ProceduralWalk(10);
  const auto truth = JointsOf(walk, 3);
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Matrix<double, 3, kEvalJointCount> moved = ((1.3 * r) * truth).colwise() + Eigen::Vector3d(100, -50, 3000);
  EXPECT_NEAR(ProcrustesError(moved, truth).mean, 0.0, 1e-6);
  EXPECT_GT(RootAlignedError(moved, truth).mean, 100.0);
}

TEST(Evaluate, ErrorsMeasurePoseDifferences) {
  const Motion walk = ProceduralWalk(40);
  const auto a = JointsOf(walk, 0), b = JointsOf(walk, 18);  // opposite legs forward
  const JointErrors pa = ProcrustesError(a, b);
  EXPECT_GT(pa.mean, 20.0);
  EXPECT_LT(pa.mean, 300.0);
  // Moving one joint by 150 mm, root-aligned: that joint's error is 150 mm.
  Eigen::Matrix<double, 3, kEvalJointCount> c = a;
  c(0, 5) += 150.0;
  const JointErrors ra = RootAlignedError(c, a);
  EXPECT_NEAR(ra.per_joint(5), 150.0, 1e-9);
  EXPECT_NEAR(ra.mean, 150.0 / kEvalJointCount, 1e-9);
  EXPECT_STREQ(EvalJointName(5), "rHand");
}

}  // namespace
}  // namespace mocapnet
