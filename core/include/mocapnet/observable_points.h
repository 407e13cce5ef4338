// Where each internal 2D point sits on the canonical armature: the one
// definition behind ObservablePoints (keypoints.h) and the refinement's
// templated kinematics (refine.h).
//
// Thread safety: ObservablePointSources() is built once, thread-safely, and
// is immutable afterwards.
#pragma once

#include <Eigen/Core>
#include <array>

#include "mocapnet/keypoints.h"

namespace mocapnet {

// Point = midpoint of the positions of `joint` and `other` when other >= 0,
// else position(joint) + rotation(joint) * offset (offset in mm, in the
// joint's frame). Joint indices are canonical armature joints.
struct ObservablePointSource {
  int joint = -1;
  int other = -1;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
};

const std::array<ObservablePointSource, keypoints::kPointCount>& ObservablePointSources();

}  // namespace mocapnet
