// Forward kinematics: world rotations and positions of every joint and end
// site, for one motion row or a batch.
//
// A joint's local transform is translate(offset + its position channels)
// followed by its rotation channels composed in file order: channels
// "Zrotation Xrotation Yrotation" give R = Rz(z) * Rx(x) * Ry(y), angles in
// degrees. world(j) = world(parent(j)) * local(j).
//
// Thread safety: pure functions; callers own the output buffers, which are
// reused without allocation once sized.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "mocapnet/armature.h"
#include "mocapnet/bvh.h"

namespace mocapnet {

struct JointTransforms {
  std::vector<Eigen::Matrix3d> rotations;  // world orientation of each joint
  std::vector<Eigen::Vector3d> positions;  // world position of each joint
};

// Rotation by `degrees` about the axis of a rotation channel type.
Eigen::Matrix3d AxisRotation(ChannelType axis, double degrees);

// Local rotation of `joint` from its rotation channels in `row`.
Eigen::Matrix3d LocalRotation(const Armature& armature, int joint, const double* row);

// The inverse of LocalRotation: writes joint `joint`'s rotation channels in
// `row` so that LocalRotation(armature, joint, row) equals the rotation `r`
// (to rounding). The joint must have exactly three rotation channels about
// distinct axes, else nothing is written and false is returned. The middle
// angle is in [-90, 90], the others in (-180, 180]; in gimbal lock (middle
// angle +-90) the last angle is 0.
bool SetLocalRotation(const Armature& armature, int joint, const Eigen::Matrix3d& r, double* row);

// Fills `out` (resized to the joint count) for the motion row `row`, which
// must hold armature.channel_count() values.
void ForwardKinematics(const Armature& armature, const double* row, JointTransforms* out);

// World positions of every joint for every frame: frames x (3 * joints),
// joint j's x, y, z in columns 3j, 3j+1, 3j+2.
Eigen::MatrixXd BatchJointPositions(const Armature& armature, const MotionMatrix& frames);

}  // namespace mocapnet
