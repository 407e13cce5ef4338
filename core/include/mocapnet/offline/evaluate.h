// Accuracy measures: MPJPE after Procrustes (similarity) alignment and
// root-aligned MPJPE, over a documented set of body joints.
//
// Thread safety: pure functions.
#pragma once

#include <Eigen/Core>
#include <array>

#include "mocapnet/kinematics.h"

namespace mocapnet {

// The 15 canonical joints errors are measured on: hip, neck, head, r/l
// shoulder (rShldr, lShldr), elbow (rForeArm, lForeArm), wrist (rHand,
// lHand), hip joint (rThigh, lThigh), knee (rShin, lShin) and ankle (rFoot,
// lFoot).
inline constexpr int kEvalJointCount = 15;
const std::array<int, kEvalJointCount>& EvalJoints();
const char* EvalJointName(int k);

// 3 x kEvalJointCount positions (mm) of the evaluation joints of a canonical pose.
Eigen::Matrix<double, 3, kEvalJointCount> EvalJointPositions(const JointTransforms& canonical_pose);

struct JointErrors {
  double mean = 0;                                 // mm
  Eigen::Matrix<double, 1, kEvalJointCount> per_joint;  // mm
};

// Mean per-joint distance after the similarity transform (scale, rotation,
// translation) that best maps `predicted` onto `truth` (Umeyama's method).
JointErrors ProcrustesError(const Eigen::Matrix<double, 3, kEvalJointCount>& predicted,
                            const Eigen::Matrix<double, 3, kEvalJointCount>& truth);
// Mean per-joint distance after translating `predicted` so the hips coincide.
JointErrors RootAlignedError(const Eigen::Matrix<double, 3, kEvalJointCount>& predicted,
                             const Eigen::Matrix<double, 3, kEvalJointCount>& truth);

}  // namespace mocapnet
