#include "mocapnet/floor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "mocapnet/kinematics.h"
#include "mocapnet/offline/procedural.h"

namespace mocapnet {
namespace {

constexpr double kFps = 30;
constexpr int kFrames = 120;

struct Feet {
  std::vector<Eigen::Vector3d> ankle[2];
  std::vector<double> sole[2];
};

Feet MeasureFeet(const Motion& m) {
  const Armature& a = m.armature;
  const int ankle[2] = {a.FindJoint("lFoot"), a.FindJoint("rFoot")}, toe[2] = {a.FindJoint("lFoot/End"), a.FindJoint("rFoot/End")};
  Feet feet;
  JointTransforms t;
  for (int r = 0; r < m.frame_count(); ++r) {
    ForwardKinematics(a, m.frames.row(r).data(), &t);
    for (int k = 0; k < 2; ++k) {
      feet.ankle[k].push_back(t.positions[ankle[k]]);
      feet.sole[k].push_back(std::min(t.positions[ankle[k]].y(), t.positions[toe[k]].y()));
    }
  }
  return feet;
}

Eigen::Vector3d RootPositionOf(const Motion& m, int row) { return {m.frames(row, 0), m.frames(row, 1), m.frames(row, 2)}; }

// The estimator's kind of error after the offline filter: every channel off
// by its own slowly varying error (first-order autoregressive, coefficient
// 0.9), of standard deviation root_mm on the root position and degrees on
// every rotation.
Motion Jittered(const Motion& m, double root_mm, double degrees, std::uint64_t seed) {
  constexpr double kKeep = 0.9;
  const double fresh = std::sqrt(1 - kKeep * kKeep);
  Motion out = m;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<double> error(out.armature.channel_count());
  for (double& e : error) e = unit(rng);
  for (int r = 0; r < out.frame_count(); ++r) {
    for (int c = 0; c < out.armature.channel_count(); ++c) {
      error[c] = kKeep * error[c] + fresh * unit(rng);
      out.frames(r, c) += error[c] * (c < 3 ? root_mm : degrees);
    }
  }
  return out;
}

// Mean horizontal movement per frame of the ankles over the frames where both
// this and the previous frame are in contact (mm / frame).
double Sliding(const Feet& feet, const std::vector<std::array<bool, 2>>& contacts) {
  double sum = 0;
  int n = 0;
  for (size_t t = 1; t < contacts.size(); ++t) {
    for (int k = 0; k < 2; ++k) {
      if (!contacts[t][k] || !contacts[t - 1][k]) continue;
      Eigen::Vector3d step = feet.ankle[k][t] - feet.ankle[k][t - 1];
      step.y() = 0;
      sum += step.norm();
      ++n;
    }
  }
  return n ? sum / n : 0.0;
}

TEST(CameraMount, UprightRotationAndMountFromUpAreInverse) {
  const CameraMount mount{20, -7, 1500};
  const Eigen::Vector3d up = UprightRotation(mount).transpose() * Eigen::Vector3d::UnitY();
  EXPECT_LT(up.z(), 0);  // looking down, the floor's normal leans toward the camera
  const CameraMount back = MountFromUp(up);
  EXPECT_NEAR(back.pitch_degrees, 20, 1e-9);
  EXPECT_NEAR(back.roll_degrees, -7, 1e-9);
  EXPECT_FALSE(ValidateCameraMount({95, 0, 1500}).ok());
  EXPECT_NE(ValidateCameraMount({0, 0, -5}).message().find("camera height"), std::string::npos);
  EXPECT_FALSE(ValidateCameraMount({0, std::nan(""), 1500}).ok());
}

TEST(GroundedWalk, PlantsTheStanceFootOnTheFloorAndMovesForward) {
  const Motion walk = GroundedWalk(kFrames, kFps, 40);
  const Feet feet = MeasureFeet(walk);
  for (int t = 0; t < kFrames; ++t) EXPECT_NEAR(std::min(feet.sole[0][t], feet.sole[1][t]), 0.0, 1e-6) << t;
  const Eigen::Vector3d travel = RootPositionOf(walk, kFrames - 1) - RootPositionOf(walk, 0);
  EXPECT_GT(std::hypot(travel.x(), travel.z()), 1500);  // 4 s of walking
}

class FloorFromTiltedCamera : public ::testing::TestWithParam<CameraMount> {};

TEST_P(FloorFromTiltedCamera, RecoversPitchRollAndHeightFromNoisyPoses) {
  const CameraMount truth = GetParam();
  const Motion world = GroundedWalk(kFrames, kFps, 40);
  const Motion seen = Jittered(ToCameraFrame(world, truth), 20, 1.0, 3);
  const FloorEstimate floor = EstimateFloor(seen, kFps);
  EXPECT_NEAR(floor.mount.pitch_degrees, truth.pitch_degrees, 2.0) << DescribeFloor(floor);
  EXPECT_NEAR(floor.mount.roll_degrees, truth.roll_degrees, 2.0) << DescribeFloor(floor);
  EXPECT_NEAR(floor.mount.height_mm, truth.height_mm, 30.0) << DescribeFloor(floor);
  EXPECT_GT(floor.contact_frames, kFrames / 2);
}

INSTANTIATE_TEST_SUITE_P(Mounts, FloorFromTiltedCamera,
                         ::testing::Values(CameraMount{0, 0, 1000}, CameraMount{15, 0, 1500}, CameraMount{30, 5, 2000},
                                           CameraMount{15, -8, 1200}));

TEST(StandOnFloor, PutsATiltedCamerasMotionUprightOnTheFloorWithItsFeetStill) {
  const CameraMount truth{15, 4, 1500};
  const Motion world = GroundedWalk(kFrames, kFps, 40);
  const Motion seen = Jittered(ToCameraFrame(world, truth), 20, 1.0, 7);
  Motion with_tpose = seen;
  with_tpose.frames.resize(kFrames + 1, seen.armature.channel_count());
  with_tpose.frames.row(0).setZero();
  with_tpose.frames.bottomRows(kFrames) = seen.frames;
  FloorEstimate floor;
  const Motion upright = StandOnFloor(with_tpose, kFps, &floor);
  ASSERT_EQ(upright.frame_count(), kFrames + 1);
  EXPECT_TRUE(upright.frames.allFinite());
  // The T-pose row stands on the floor above the origin; the first frame's root is above the origin too.
  for (int c = 3; c < upright.armature.channel_count(); ++c) EXPECT_EQ(upright.frames(0, c), 0.0);
  EXPECT_NEAR(upright.frames(0, 0), 0, 1e-9);
  EXPECT_NEAR(upright.frames(1, 0), 0, 1e-9);
  EXPECT_NEAR(upright.frames(1, 2), 0, 1e-9);

  Motion frames = upright;
  frames.frames = upright.frames.bottomRows(kFrames);
  const Feet out = MeasureFeet(frames), camera = MeasureFeet(seen), truth_feet = MeasureFeet(world);
  // The truth's contacts (its stance foot) are where the output's feet must be on the floor and still.
  const std::vector<std::array<bool, 2>> contacts = DetectContacts(TrackFeet(world, Eigen::Vector3d::UnitY(), 0, kFps));
  double height_error = 0;
  int n = 0;
  for (int t = 0; t < kFrames; ++t) {
    for (int k = 0; k < 2; ++k) {
      if (!contacts[t][k]) continue;
      height_error += std::fabs(out.ankle[k][t].y() - truth_feet.ankle[k][t].y());
      ++n;
    }
  }
  ASSERT_GT(n, kFrames / 2);
  EXPECT_LT(height_error / n, 30.0);
  const double sliding = Sliding(out, contacts), before = Sliding(camera, contacts);
  EXPECT_LT(sliding, 10.0) << "before locking: " << before;  // the goal of issue 26
  EXPECT_LT(sliding, 0.5 * before);  // the drift the locking removed
  // No pops: locking adds no jump to the fastest ankle movement of the motion it locked.
  Motion unlocked = ToUpright(seen, floor);
  const Feet free = MeasureFeet(unlocked);
  double fastest_free = 0, fastest = 0;
  for (int t = 1; t < kFrames; ++t) {
    for (int k = 0; k < 2; ++k) {
      fastest_free = std::max(fastest_free, (free.ankle[k][t] - free.ankle[k][t - 1]).norm());
      fastest = std::max(fastest, (out.ankle[k][t] - out.ankle[k][t - 1]).norm());
    }
  }
  EXPECT_LT(fastest, fastest_free + 30.0);
}

TEST(DetectContacts, NeedsLowAndSlowAndDoesNotFlicker) {
  FootTrack track;
  for (int t = 0; t < 30; ++t) {
    // Foot 0: planted, with one frame a little above the entry height (held by hysteresis).
    // Foot 1: low but moving fast, except two slow frames (too short to count).
    track.height_mm.push_back({t == 10 ? kContactHeightMm + 10 : 10.0, 10.0});
    track.speed_mm_per_s.push_back({50.0, t == 20 || t == 21 ? 50.0 : 2000.0});
  }
  const std::vector<std::array<bool, 2>> c = DetectContacts(track);
  for (int t = 0; t < 30; ++t) {
    EXPECT_TRUE(c[t][0]) << t;
    EXPECT_FALSE(c[t][1]) << t;
  }
}

TEST(EstimateFloor, AnEmptyOrOneFrameMotionGivesAFiniteFloor) {
  Motion empty;
  empty.armature = CanonicalArmature();
  empty.frames.resize(0, canonical::kChannelCount);
  const FloorEstimate none = EstimateFloor(empty, kFps);
  EXPECT_EQ(none.mount.pitch_degrees, 0);
  const Motion one = GroundedWalk(1, kFps);
  const FloorEstimate single = EstimateFloor(one, kFps);
  EXPECT_TRUE(std::isfinite(single.mount.pitch_degrees) && std::isfinite(single.mount.height_mm));
  EXPECT_EQ(StandOnFloor(one, kFps).frame_count(), 1);
}

}  // namespace
}  // namespace mocapnet
