#include "mocapnet/offline/procedural.h"

#include <cmath>

#include "mocapnet/kinematics.h"

namespace mocapnet {

Motion ProceduralWalk(int frames, double fps, double cycle_seconds) {
  Motion m;
  m.armature = CanonicalArmature();
  m.frame_time = 1.0 / fps;
  m.frames = MotionMatrix::Zero(frames, canonical::kChannelCount);
  const Armature& a = m.armature;
  auto set = [&](int f, const char* joint, ChannelType axis, double degrees) {
    m.frames(f, a.FindChannel(canonical::Joint(joint), axis)) = degrees;
  };
  using C = ChannelType;
  for (int f = 0; f < frames; ++f) {
    const double phase = 2.0 * M_PI * f / (fps * cycle_seconds);
    const double s = std::sin(phase), c = std::cos(phase);
    set(f, "rThigh", C::kXrotation, -25 * s);
    set(f, "lThigh", C::kXrotation, 25 * s);
    set(f, "rShin", C::kXrotation, 30 * (1 + c));
    set(f, "lShin", C::kXrotation, 30 * (1 - c));
    set(f, "rShldr", C::kZrotation, 70);   // arms down from the T-pose
    set(f, "lShldr", C::kZrotation, -70);
    set(f, "rShldr", C::kYrotation, 20 * s);
    set(f, "lShldr", C::kYrotation, 20 * s);
    set(f, "rForeArm", C::kYrotation, 25 + 10 * s);
    set(f, "lForeArm", C::kYrotation, -25 + 10 * s);
    set(f, "abdomen", C::kYrotation, 6 * s);
    set(f, "neck", C::kXrotation, 5 * c);
    set(f, "hip", C::kYposition, 15 * std::cos(2 * phase));
  }
  return m;
}

Motion GroundedWalk(int frames, double fps, double heading_degrees) {
  Motion m = ProceduralWalk(frames, fps);
  const Armature& a = m.armature;
  const int ankle[2] = {a.FindJoint("lFoot"), a.FindJoint("rFoot")}, toe[2] = {a.FindJoint("lFoot/End"), a.FindJoint("rFoot/End")};
  const Eigen::Matrix3d turn = AxisRotation(ChannelType::kYrotation, heading_degrees);
  JointTransforms t;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero(), previous[2];
  for (int f = 0; f < frames; ++f) {
    double* row = m.frames.row(f).data();
    ForwardKinematics(a, row, &t);  // in place: root at (0, y, 0), unturned
    double sole[2];
    for (int k = 0; k < 2; ++k) sole[k] = std::min(t.positions[ankle[k]].y(), t.positions[toe[k]].y());
    const int stance = sole[0] <= sole[1] ? 0 : 1;
    if (f > 0) {
      Eigen::Vector3d step = t.positions[ankle[stance]] - previous[stance];
      step.y() = 0;
      offset -= step;
    }
    for (int k = 0; k < 2; ++k) previous[k] = t.positions[ankle[k]];
    const Eigen::Vector3d root = turn * (Eigen::Vector3d(0, row[1] - sole[stance], 0) + offset);
    row[0] = root.x();
    row[1] = root.y();
    row[2] = root.z();
    TurnRootAboutVertical(heading_degrees, row);
  }
  return m;
}

PoseLibrary ProceduralWalkLibrary(int frames) {
  PoseLibrary library;
  library.clip_names = {"procedural walk"};
  library.clip_first_pose = {0};
  const Motion walk = ProceduralWalk(frames);
  library.clip_pose_interval = {walk.frame_time};
  library.poses = walk.frames;
  return library;
}

}  // namespace mocapnet
