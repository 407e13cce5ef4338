#include "mocapnet/sequence.h"

#include <gtest/gtest.h>

#include "test_models.h"

namespace mocapnet {
namespace {

using testing_models::Estimated;

TEST(MotionAssembler, TPoseFirstThenHoldsThePreviousPose) {
  MotionAssembler a(1.0 / 25);
  a.AddMissing(true);          // before the first estimate: takes the first estimate
  a.AddEstimate(Estimated(1));
  a.AddMissing(false);         // holds 1
  PoseEstimate failed = Estimated(9);
  failed.result = FrameResult::kTooFewPoints;
  a.AddEstimate(failed);       // holds 1 as well
  a.AddEstimate(Estimated(2));
  a.AddMissing(true);          // holds 2
  const Motion m = a.Finish();
  ASSERT_EQ(m.frame_count(), 1 + 6);
  EXPECT_EQ(a.estimated(), 2);
  EXPECT_EQ(a.no_person(), 2);
  EXPECT_EQ(a.too_few_points(), 2);
  EXPECT_DOUBLE_EQ(m.frame_time, 0.04);
  // Frame 0: the T-pose at the first estimate's root position.
  for (int c = 0; c < 3; ++c) EXPECT_EQ(m.frames(0, c), 1.0);
  for (int c = 3; c < canonical::kChannelCount; ++c) EXPECT_EQ(m.frames(0, c), 0.0);
  const double expected[6] = {1, 1, 1, 1, 2, 2};
  for (int f = 0; f < 6; ++f) EXPECT_EQ(m.frames(f + 1, 50), expected[f]) << f;
}

TEST(MotionAssembler, FilledFramesShowTheirChannelsButCountAsMissing) {
  MotionAssembler a(1.0 / 30);
  a.AddEstimate(Estimated(1));
  PoseEstimate filled = Estimated(5);
  filled.result = FrameResult::kFilled;  // e.g. interpolated by SmoothOffline
  a.AddEstimate(filled, /*no_person=*/true);
  a.AddEstimate(filled);
  const Motion m = a.Finish();
  EXPECT_EQ(a.estimated(), 1);
  EXPECT_EQ(a.no_person(), 1);
  EXPECT_EQ(a.too_few_points(), 1);
  EXPECT_EQ(m.frames(2, 50), 5.0);
  EXPECT_EQ(m.frames(3, 50), 5.0);
}

TEST(MotionAssembler, NothingEstimatedGivesTheFallbackEverywhere) {
  MotionAssembler a(1.0 / 30);
  a.AddMissing(true);
  a.AddMissing(false);
  const Motion m = a.Finish();
  ASSERT_EQ(m.frame_count(), 3);
  EXPECT_EQ(a.estimated(), 0);
  EXPECT_EQ(m.frames(2, 2), Estimator::FallbackChannels()[2]);
  EXPECT_TRUE(m.frames.allFinite());
}

}  // namespace
}  // namespace mocapnet
