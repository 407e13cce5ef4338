#include "mocapnet/offline/procedural.h"

#include <cmath>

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
