#include "mocapnet/offline/evaluate.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "mocapnet/armature.h"

namespace mocapnet {

namespace {
const char* const kNames[kEvalJointCount] = {"hip", "neck", "head", "rShldr", "rForeArm", "rHand", "lShldr", "lForeArm",
                                           "lHand", "rThigh", "rShin", "rFoot", "lThigh", "lShin", "lFoot"};

JointErrors Distances(const Eigen::Matrix<double, 3, kEvalJointCount>& a,
                      const Eigen::Matrix<double, 3, kEvalJointCount>& b) {
  JointErrors e;
  e.per_joint = (a - b).colwise().norm();
  e.mean = e.per_joint.mean();
  return e;
}
}  // namespace

const std::array<int, kEvalJointCount>& EvalJoints() {
  static const std::array<int, kEvalJointCount> joints = [] {
    std::array<int, kEvalJointCount> j;
    for (int k = 0; k < kEvalJointCount; ++k) j[k] = canonical::Joint(kNames[k]);
    return j;
  }();
  return joints;
}

const char* EvalJointName(int k) { return kNames[k]; }

Eigen::Matrix<double, 3, kEvalJointCount> EvalJointPositions(const JointTransforms& pose) {
  Eigen::Matrix<double, 3, kEvalJointCount> p;
  for (int k = 0; k < kEvalJointCount; ++k) p.col(k) = pose.positions[EvalJoints()[k]];
  return p;
}

JointErrors ProcrustesError(const Eigen::Matrix<double, 3, kEvalJointCount>& predicted,
                            const Eigen::Matrix<double, 3, kEvalJointCount>& truth) {
  const Eigen::Matrix4d t = Eigen::umeyama(predicted, truth, true);
  const Eigen::Matrix<double, 3, kEvalJointCount> aligned =
      (t.topLeftCorner<3, 3>() * predicted).colwise() + t.topRightCorner<3, 1>();
  return Distances(aligned, truth);
}

JointErrors RootAlignedError(const Eigen::Matrix<double, 3, kEvalJointCount>& predicted,
                             const Eigen::Matrix<double, 3, kEvalJointCount>& truth) {
  const Eigen::Vector3d shift = truth.col(0) - predicted.col(0);
  return Distances(predicted.colwise() + shift, truth);
}

}  // namespace mocapnet
