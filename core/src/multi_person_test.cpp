#include "mocapnet/multi_person.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "test_models.h"

namespace mocapnet {
namespace {

const Camera kCamera = Camera::ForFrame(1920, 1080);

// A walk pose moved sideways by du (normalized camera units).
Keypoints2D Shifted(const Keypoints2D& base, double du) {
  Keypoints2D k = base;
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    if (k.visible(p)) k.Set(p, static_cast<float>(k.u(p) + du), k.v(p));
  }
  return k;
}

// Two people (left and right of the centre, the right one leaving for 5
// frames after frame 10), detector order shuffled. truth[f][d]: who is detection d.
struct TwoPeople {
  std::vector<KeypointFrame> frames;
  std::vector<std::vector<int>> truth;
};

TwoPeople MakeTwoPeople(int count, bool with_ids) {
  const std::vector<Keypoints2D> walk = testing_models::WalkKeypoints(1);
  std::mt19937_64 rng(3);
  TwoPeople out;
  for (int f = 0; f < count; ++f) {
    KeypointFrame frame;
    frame.frame_number = 100 + f;
    std::vector<int> who = {0, 1};
    if (f >= 10 && f < 15) who.pop_back();
    std::shuffle(who.begin(), who.end(), rng);
    for (int p : who) {
      DetectedPerson d = ToBody25(Shifted(walk[0], (p == 0 ? -0.35 : 0.35) + 0.002 * f), kCamera);
      d.detector_id = with_ids ? 10 + p : -1;
      frame.people.push_back(d);
    }
    out.frames.push_back(frame);
    out.truth.push_back(who);
  }
  return out;
}

TEST(TrackSequence, GivesEachPersonOneTrackAcrossShuffledFramesAndAShortAbsence) {
  for (bool with_ids : {false, true}) {
    const TwoPeople scene = MakeTwoPeople(40, with_ids);
    Result<TrackedSequence> tracked = TrackSequence(scene.frames, kCamera, 0.1f, TrackerOptions{}, "scene");
    ASSERT_TRUE(tracked.ok()) << tracked.status().message();
    ASSERT_EQ(tracked->people, (std::vector<int>{0, 1}));
    std::vector<int> track_of(2, -1);
    for (size_t f = 0; f < scene.frames.size(); ++f) {
      for (size_t d = 0; d < scene.truth[f].size(); ++d) {
        const int who = scene.truth[f][d], track = tracked->track[f][d];
        if (track_of[who] < 0) track_of[who] = track;
        ASSERT_EQ(track, track_of[who]) << "frame " << f << (with_ids ? " with ids" : " without ids");
      }
    }
    const TrackInfo& right = tracked->tracks[track_of[1]];
    EXPECT_EQ(right.observed, 35);
    EXPECT_EQ(right.detector_id, with_ids ? 11 : -1);
    EXPECT_EQ(tracked->frame_numbers.front(), 100);
  }
}

TEST(TrackSequence, TheMainPersonFramesFollowOnePerformerThroughout) {
  const TwoPeople scene = MakeTwoPeople(40, false);
  Result<TrackedSequence> tracked = TrackSequence(scene.frames, kCamera, 0.1f, TrackerOptions{}, "scene");
  ASSERT_TRUE(tracked.ok());
  const int first = scene.truth[0][tracked->main[0]];
  for (size_t f = 0; f < scene.frames.size(); ++f) {
    ASSERT_GE(tracked->main[f], 0);
    ASSERT_EQ(scene.truth[f][tracked->main[f]], first) << "frame " << f;
  }
  const PersonFrames main = MainPersonFrames(*tracked);
  EXPECT_EQ(main.source.size(), 40u);
}

TEST(TrackSequence, NamesTheFrameAndPersonOfABadDetection) {
  TwoPeople scene = MakeTwoPeople(5, false);
  scene.frames[3].people[1].body[7] = std::nanf("");
  Result<TrackedSequence> tracked = TrackSequence(scene.frames, kCamera, 0.1f, TrackerOptions{}, "clip");
  ASSERT_FALSE(tracked.ok());
  EXPECT_NE(tracked.status().message().find("clip frame 103 person 1"), std::string::npos)
      << tracked.status().message();
}

TEST(TrackFrames, SpansTheTrackWithNoPersonWhereItWasNotMatched) {
  const TwoPeople scene = MakeTwoPeople(30, true);
  Result<TrackedSequence> tracked = TrackSequence(scene.frames, kCamera, 0.1f, TrackerOptions{}, "scene");
  ASSERT_TRUE(tracked.ok());
  const int right = tracked->tracks[0].detector_id == 11 ? 0 : 1;
  const PersonFrames frames = TrackFrames(*tracked, right);
  ASSERT_EQ(frames.source.size(), 30u);
  EXPECT_EQ(std::count(frames.source.begin(), frames.source.end(), -1), 5);
  EXPECT_EQ(frames.source[10], -1);
  EXPECT_EQ(frames.points.size(), 25u);
}

TEST(EstimateSequences, GivesEveryPersonTheMotionOfConvertingThemAlone) {
  const TwoPeople scene = MakeTwoPeople(300, false);  // more frames than one batch
  Result<TrackedSequence> tracked = TrackSequence(scene.frames, kCamera, 0.1f, TrackerOptions{}, "scene");
  ASSERT_TRUE(tracked.ok());
  const Estimator estimator(testing_models::SmallModel());
  TemporalOptions options;
  options.filter = FilterMode::kOffline;
  const std::vector<PersonFrames> both = {TrackFrames(*tracked, 0), TrackFrames(*tracked, 1)};
  Result<std::vector<SequenceMotion>> together = EstimateSequences(estimator, options, 30, both);
  ASSERT_TRUE(together.ok());
  ASSERT_EQ(together->size(), 2u);
  for (int k = 0; k < 2; ++k) {
    Result<std::vector<SequenceMotion>> alone = EstimateSequences(estimator, options, 30, {&both[k], 1});
    ASSERT_TRUE(alone.ok());
    const Motion a = (*together)[k].Finish(), b = alone->front().Finish();
    ASSERT_EQ(a.frame_count(), 301);
    EXPECT_EQ(a.frames, b.frames) << "person " << k;
  }
}

}  // namespace
}  // namespace mocapnet
