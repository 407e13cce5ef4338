#include "mocapnet/offline/reprojection.h"

#include <gtest/gtest.h>

#include "mocapnet/kinematics.h"

namespace mocapnet {
namespace {

int Channel(const char* joint, ChannelType type) {
  const Armature& a = CanonicalArmature();
  return a.FindChannel(a.FindJoint(joint), type);
}

// A bent pose facing the camera, 3 m in front of it.
std::array<double, canonical::kChannelCount> Pose() {
  std::array<double, canonical::kChannelCount> row{};
  row[0] = 150, row[1] = -100, row[2] = 3000;
  row[Channel("hip", ChannelType::kYrotation)] = 160;
  row[Channel("rShldr", ChannelType::kZrotation)] = 40;
  row[Channel("lForeArm", ChannelType::kYrotation)] = -50;
  row[Channel("rThigh", ChannelType::kXrotation)] = -30;
  return row;
}

// The camera's view of the row, every point visible, each pixel mapped by `warp`.
template <typename Warp>
Keypoints2D Seen(const std::array<double, canonical::kChannelCount>& row, const Camera& camera, Warp warp) {
  JointTransforms t;
  ForwardKinematics(CanonicalArmature(), row.data(), &t);
  const auto world = ObservablePoints(t);
  Keypoints2D k;
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    const Eigen::Vector2d px = warp(camera.Project(WorldToCamera(world[p])));
    k.Set(p, static_cast<float>((px.x() - camera.cx) / camera.fx), static_cast<float>((px.y() - camera.cy) / camera.fy));
  }
  return k;
}

double TorsoPixels(const Keypoints2D& k, const Camera& c) {
  using namespace keypoints;
  return std::hypot((k.u(kNeck) - k.u(kMidHip)) * c.fx, (k.v(kNeck) - k.v(kMidHip)) * c.fy);
}

const Camera kCamera = Camera::ForFrame(1920, 1080);

TEST(Reprojection, APoseSeenExactlyAsItProjectsIsZeroRawAndFitted) {
  const auto row = Pose();
  Reprojection r;
  ASSERT_TRUE(MeasureReprojection(row.data(), Seen(row, kCamera, [](Eigen::Vector2d p) -> Eigen::Vector2d { return p; }), kCamera, &r));
  for (int g = 0; g < kReprojectionGroups; ++g) {
    EXPECT_GT(r.count[g], 0) << ReprojectionGroupName(g);
    EXPECT_NEAR(r.raw[g], 0, 1e-4) << ReprojectionGroupName(g);
    EXPECT_NEAR(r.fitted[g], 0, 1e-4) << ReprojectionGroupName(g);
  }
}

TEST(Reprojection, KeypointsShiftedByAKnownOffsetGiveThatOffsetOverTheTorsoRawAndNothingAfterTheFit) {
  const auto row = Pose();
  const Keypoints2D shifted = Seen(row, kCamera, [](Eigen::Vector2d p) -> Eigen::Vector2d { return p + Eigen::Vector2d(6, 8); });
  Reprojection r;
  ASSERT_TRUE(MeasureReprojection(row.data(), shifted, kCamera, &r));
  const double expected = 10 / TorsoPixels(shifted, kCamera);  // |(6, 8)| = 10 px
  for (int g = 0; g < kReprojectionGroups; ++g) {
    EXPECT_NEAR(r.raw[g], expected, 1e-4) << ReprojectionGroupName(g);
    EXPECT_NEAR(r.fitted[g], 0, 1e-4) << ReprojectionGroupName(g);
  }
}

TEST(Reprojection, EachPointKeepsItsSignedOffset) {
  const auto row = Pose();
  const Keypoints2D shifted = Seen(row, kCamera, [](Eigen::Vector2d p) -> Eigen::Vector2d { return p + Eigen::Vector2d(6, 8); });
  Reprojection r;
  ASSERT_TRUE(MeasureReprojection(row.data(), shifted, kCamera, &r));
  const double torso = TorsoPixels(shifted, kCamera);
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    EXPECT_EQ(r.point_count[p], 1);
    EXPECT_NEAR(r.point_dx[p], -6 / torso, 1e-4) << "the projection sits left of the keypoint";
    EXPECT_NEAR(r.point_dy[p], -8 / torso, 1e-4) << "and above it";
    EXPECT_NEAR(r.point_raw[p], 10 / torso, 1e-4);
  }
}

TEST(Reprojection, TheFingersAreTheHandPointsButTheWrists) {
  const auto row = Pose();
  // Only the fingers moved, 10 px each: the body group sees nothing of it.
  Keypoints2D seen = Seen(row, kCamera, [](Eigen::Vector2d p) -> Eigen::Vector2d { return p; });
  const Keypoints2D moved = Seen(row, kCamera, [](Eigen::Vector2d p) -> Eigen::Vector2d { return p + Eigen::Vector2d(0, 10); });
  for (int p = keypoints::kBodyPoints; p < keypoints::kPointCount; ++p) {
    if (p != keypoints::kLeftHandFirst && p != keypoints::kRightHandFirst) seen.Set(p, moved.u(p), moved.v(p));
  }
  Reprojection r;
  ASSERT_TRUE(MeasureReprojection(row.data(), seen, kCamera, &r));
  EXPECT_EQ(r.count[kReprojectFingers], 2 * (keypoints::kHandPoints - 1));
  EXPECT_EQ(r.count[kReprojectBody], keypoints::kBodyPoints);
  EXPECT_NEAR(r.raw[kReprojectBody], 0, 1e-6);
  EXPECT_NEAR(r.raw[kReprojectFingers], 10 / TorsoPixels(seen, kCamera), 1e-4);
  EXPECT_EQ(ReprojectionGroupName(kReprojectFingers), "fingers");
}

TEST(Reprojection, TheSimilarityFitRemovesAPureScaleRotationAndShift) {
  const auto row = Pose();
  const Eigen::Rotation2Dd turn(0.2);
  const Keypoints2D moved = Seen(row, kCamera, [&](Eigen::Vector2d p) -> Eigen::Vector2d {
    return Eigen::Vector2d(900, 500) + 1.3 * (turn * (p - Eigen::Vector2d(960, 540)));
  });
  Reprojection r;
  ASSERT_TRUE(MeasureReprojection(row.data(), moved, kCamera, &r));
  EXPECT_GT(r.raw[kReprojectAll], 0.05);
  for (int g = 0; g < kReprojectionGroups; ++g) EXPECT_NEAR(r.fitted[g], 0, 1e-4) << ReprojectionGroupName(g);
}

TEST(Reprojection, OneElbowOffCountsInTheElbowsGroupAlone) {
  const auto row = Pose();
  Keypoints2D k = Seen(row, kCamera, [](Eigen::Vector2d p) -> Eigen::Vector2d { return p; });
  const double torso = TorsoPixels(k, kCamera);
  k.Set(keypoints::kRElbow, k.u(keypoints::kRElbow) + static_cast<float>(20 / kCamera.fx), k.v(keypoints::kRElbow));
  Reprojection r;
  ASSERT_TRUE(MeasureReprojection(row.data(), k, kCamera, &r));
  EXPECT_EQ(r.count[kReprojectElbows], 2);
  EXPECT_NEAR(r.raw[kReprojectElbows], 20 / torso / 2, 1e-4);  // one of the two elbows 20 px off
  EXPECT_NEAR(r.raw[kReprojectTorso], 0, 1e-4);
  EXPECT_NEAR(r.raw[kReprojectAll], 20 / torso / keypoints::kPointCount, 1e-4);
}

TEST(Reprojection, AFrameWithoutNeckOrMidhipIsNotMeasured) {
  const auto row = Pose();
  Keypoints2D k = Seen(row, kCamera, [](Eigen::Vector2d p) -> Eigen::Vector2d { return p; });
  k.Hide(keypoints::kMidHip);
  Reprojection r;
  EXPECT_FALSE(MeasureReprojection(row.data(), k, kCamera, &r));
}

TEST(Reprojection, TheMeanTakesEachGroupOverTheFramesThatHadIt) {
  Reprojection a, b;
  a.raw[kReprojectElbows] = 0.1, a.count[kReprojectElbows] = 2;
  b.raw[kReprojectElbows] = 0.3, b.count[kReprojectElbows] = 1;
  b.raw[kReprojectFeet] = 0.2, b.count[kReprojectFeet] = 2;
  ReprojectionMean mean;
  mean.Add(a);
  mean.Add(b);
  const Reprojection m = mean.Mean();
  EXPECT_EQ(mean.frames(), 2);
  EXPECT_NEAR(m.raw[kReprojectElbows], 0.2, 1e-12);
  EXPECT_NEAR(m.raw[kReprojectFeet], 0.2, 1e-12);
  EXPECT_EQ(m.count[kReprojectFeet], 1);
}

}  // namespace
}  // namespace mocapnet
