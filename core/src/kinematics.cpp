#include "mocapnet/kinematics.h"

#include <algorithm>
#include <cmath>

namespace mocapnet {

Eigen::Matrix3d AxisRotation(ChannelType axis, double degrees) {
  const double r = degrees * (M_PI / 180.0);
  switch (axis) {
    case ChannelType::kXrotation: return Eigen::AngleAxisd(r, Eigen::Vector3d::UnitX()).toRotationMatrix();
    case ChannelType::kYrotation: return Eigen::AngleAxisd(r, Eigen::Vector3d::UnitY()).toRotationMatrix();
    case ChannelType::kZrotation: return Eigen::AngleAxisd(r, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    default: return Eigen::Matrix3d::Identity();
  }
}

Eigen::Matrix3d LocalRotation(const Armature& armature, int joint, const double* row) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  const int first = armature.first_channel[joint];
  for (int k = 0; k < armature.channel_counts[joint]; ++k) {
    const ChannelType type = armature.channel_types[first + k];
    if (IsRotation(type)) r = r * AxisRotation(type, row[first + k]);
  }
  return r;
}

bool SetLocalRotation(const Armature& armature, int joint, const Eigen::Matrix3d& r, double* row) {
  int channel[3], axis[3], found = 0;
  const int first = armature.first_channel[joint];
  for (int k = 0; k < armature.channel_counts[joint]; ++k) {
    const ChannelType type = armature.channel_types[first + k];
    if (!IsRotation(type)) continue;
    if (found == 3) return false;
    channel[found] = first + k;
    axis[found++] = static_cast<int>(type) - static_cast<int>(ChannelType::kXrotation);
  }
  if (found != 3 || axis[0] == axis[1] || axis[1] == axis[2] || axis[0] == axis[2]) return false;
  // R = R_i(a) R_j(b) R_k(c). s = +1 when (i, j, k) is a cyclic order of
  // (x, y, z), -1 otherwise; then R(i,k) = s sin b, and a, c follow from the
  // row i and column k entries.
  const int i = axis[0], j = axis[1], k = axis[2];
  const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  const double sin_b = std::clamp(s * r(i, k), -1.0, 1.0);
  double a, c;
  const double b = std::asin(sin_b);
  if (std::fabs(sin_b) < 1.0 - 1e-12) {
    a = std::atan2(-s * r(j, k), r(k, k));
    c = std::atan2(-s * r(i, j), r(i, i));
  } else {  // gimbal lock: only a + c (or a - c) is defined; put it all in a
    c = 0.0;
    a = std::atan2(s * r(k, j), r(j, j));
  }
  constexpr double kDegrees = 180.0 / M_PI;
  row[channel[0]] = a * kDegrees;
  row[channel[1]] = b * kDegrees;
  row[channel[2]] = c * kDegrees;
  return true;
}

namespace {
Eigen::Vector3d LocalTranslation(const Armature& armature, int joint, const double* row) {
  Eigen::Vector3d t = armature.offsets[joint];
  const int first = armature.first_channel[joint];
  for (int k = 0; k < armature.channel_counts[joint]; ++k) {
    const ChannelType type = armature.channel_types[first + k];
    if (!IsRotation(type)) t[static_cast<int>(type)] += row[first + k];
  }
  return t;
}
}  // namespace

void ForwardKinematics(const Armature& armature, const double* row, JointTransforms* out) {
  const int n = armature.joint_count();
  out->rotations.resize(n);
  out->positions.resize(n);
  for (int j = 0; j < n; ++j) {
    const Eigen::Matrix3d local = LocalRotation(armature, j, row);
    const Eigen::Vector3d t = LocalTranslation(armature, j, row);
    const int p = armature.parents[j];
    if (p < 0) {
      out->rotations[j] = local;
      out->positions[j] = t;
    } else {
      out->positions[j] = out->positions[p] + out->rotations[p] * t;
      out->rotations[j] = out->rotations[p] * local;
    }
  }
}

Eigen::MatrixXd BatchJointPositions(const Armature& armature, const MotionMatrix& frames) {
  const int n = armature.joint_count();
  Eigen::MatrixXd positions(frames.rows(), 3 * n);
  JointTransforms pose;
  for (Eigen::Index f = 0; f < frames.rows(); ++f) {
    ForwardKinematics(armature, frames.row(f).data(), &pose);
    for (int j = 0; j < n; ++j) positions.block<1, 3>(f, 3 * j) = pose.positions[j].transpose();
  }
  return positions;
}

}  // namespace mocapnet
