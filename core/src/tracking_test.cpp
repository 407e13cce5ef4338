#include "mocapnet/tracking.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace mocapnet {
namespace {

// A standing figure: every body point, centred at (u, v) (its midhip),
// torso length `torso` in normalized camera units.
Keypoints2D Figure(double u, double v, double torso = 0.1) {
  static const double kOffsets[keypoints::kBodyPoints][2] = {
      {0, -1.3}, {0, -1}, {-0.4, -1}, {-0.5, -0.5}, {-0.55, 0}, {0.4, -1}, {0.5, -0.5}, {0.55, 0}, {0, 0},
      {-0.2, 0}, {-0.22, 0.8}, {-0.22, 1.6}, {0.2, 0}, {0.22, 0.8}, {0.22, 1.6}, {-0.08, -1.38}, {0.08, -1.38},
      {-0.15, -1.33}, {0.15, -1.33}, {0.3, 1.7}, {0.35, 1.7}, {0.2, 1.65}, {-0.3, 1.7}, {-0.35, 1.7}, {-0.2, 1.65}};
  Keypoints2D k;
  for (int p = 0; p < keypoints::kBodyPoints; ++p) {
    k.Set(p, static_cast<float>(u + torso * kOffsets[p][0]), static_cast<float>(v + torso * kOffsets[p][1]));
  }
  return k;
}

// Feeds `people` to the tracker with their order shuffled; returns the
// track of each person in the original order.
std::vector<int> UpdateShuffled(Tracker* tracker, const std::vector<Keypoints2D>& people, std::mt19937_64* rng,
                                const std::vector<int>& ids = {}) {
  std::vector<int> order(people.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::shuffle(order.begin(), order.end(), *rng);
  std::vector<Keypoints2D> shuffled;
  std::vector<int> shuffled_ids;
  for (int i : order) {
    shuffled.push_back(people[i]);
    if (!ids.empty()) shuffled_ids.push_back(ids[i]);
  }
  const std::vector<int> tracks = tracker->Update(shuffled, shuffled_ids);
  std::vector<int> out(people.size());
  for (size_t k = 0; k < order.size(); ++k) out[order[k]] = tracks[k];
  return out;
}

TEST(Tracker, KeepsThreePeopleApartWhateverTheDetectorOrder) {
  Tracker tracker{TrackerOptions{}};
  std::mt19937_64 rng(1);
  std::vector<int> first;
  for (int f = 0; f < 100; ++f) {
    const double sway = 0.01 * std::sin(f * 0.3);
    const std::vector<int> tracks = UpdateShuffled(
        &tracker, {Figure(-0.4 + sway, 0.1), Figure(0 - sway, 0.1), Figure(0.4 + sway, 0.12, 0.08)}, &rng);
    if (f == 0) first = tracks;
    ASSERT_EQ(tracks, first) << "frame " << f;
  }
  std::sort(first.begin(), first.end());
  EXPECT_EQ(first, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(tracker.tracks().size(), 3u) << "no track was started twice";
  for (int id = 0; id < 3; ++id) EXPECT_TRUE(tracker.confirmed(id));
}

TEST(Tracker, FollowsTwoPeopleWalkingThroughEachOtherByTheirMotion) {
  // Same size and height: at the crossing they coincide, and only the
  // motion prediction tells them apart afterwards.
  Tracker tracker{TrackerOptions{}};
  std::mt19937_64 rng(2);
  for (int f = 0; f <= 60; ++f) {
    const double x = -0.3 + 0.01 * f;
    const std::vector<int> tracks = UpdateShuffled(&tracker, {Figure(x, 0.1), Figure(-x, 0.1)}, &rng);
    if (f == 30) continue;  // they coincide: either assignment is right
    ASSERT_EQ(tracks, (std::vector<int>{0, 1})) << "frame " << f;
  }
}

TEST(Tracker, BridgesAnOcclusionShorterThanTheMaximumGap) {
  TrackerOptions options;
  options.max_gap_frames = 10;
  Tracker tracker(options);
  std::mt19937_64 rng(3);
  for (int f = 0; f < 40; ++f) {
    const double x = 0.005 * f;
    std::vector<Keypoints2D> people = {Figure(-0.3, 0.1)};
    const bool hidden = f >= 10 && f < 20;  // 10 frames behind something
    if (!hidden) people.push_back(Figure(x, 0.1));
    const std::vector<int> tracks = UpdateShuffled(&tracker, people, &rng);
    ASSERT_EQ(tracks[0], 0) << "frame " << f;
    if (!hidden) {
      ASSERT_EQ(tracks[1], 1) << "frame " << f;
    }
  }
  EXPECT_EQ(tracker.tracks().size(), 2u);
  EXPECT_EQ(tracker.tracks()[1].observed, 30);
}

TEST(Tracker, EndsATrackUnseenForLongerThanTheMaximumGapAndStartsANewOne) {
  TrackerOptions options;
  options.max_gap_frames = 5;
  Tracker tracker(options);
  for (int f = 0; f < 20; ++f) {
    if (f >= 5 && f < 11) {  // 6 frames away
      tracker.Update(std::vector<Keypoints2D>{});
      continue;
    }
    const std::vector<int> tracks = tracker.Update(std::vector<Keypoints2D>{Figure(0, 0.1)});
    ASSERT_EQ(tracks[0], f < 5 ? 0 : 1) << "frame " << f;
  }
  ASSERT_EQ(tracker.tracks().size(), 2u);
  EXPECT_TRUE(tracker.tracks()[0].ended);
  EXPECT_EQ(tracker.tracks()[0].last_frame, 4);
  EXPECT_EQ(tracker.tracks()[1].first_frame, 11);
}

TEST(Tracker, StartsANewTrackForADetectionFarFromEveryTrack) {
  Tracker tracker{TrackerOptions{}};
  tracker.Update(std::vector<Keypoints2D>{Figure(-0.5, 0.1)});
  EXPECT_EQ(tracker.Update(std::vector<Keypoints2D>{Figure(0.5, 0.1)}), std::vector<int>{1})
      << "a person appearing elsewhere is not the one who was here";
}

TEST(Tracker, FollowsDetectorIdentitiesOverKeypointDistance) {
  Tracker tracker{TrackerOptions{}};
  std::mt19937_64 rng(4);
  // Two people who swap places between every frame: only the ids say who is who.
  for (int f = 0; f < 10; ++f) {
    const double x = f % 2 ? 0.2 : -0.2;
    const std::vector<int> tracks = UpdateShuffled(&tracker, {Figure(x, 0.1), Figure(-x, 0.1)}, &rng, {7, 3});
    ASSERT_EQ(tracks, (std::vector<int>{0, 1})) << "frame " << f;
  }
  EXPECT_EQ(tracker.tracks()[0].detector_id, 7);
  EXPECT_EQ(tracker.tracks()[1].detector_id, 3);
}

TEST(Tracker, TreatsAnIdentityRepeatedWithinAFrameAsNone) {
  Tracker tracker{TrackerOptions{}};
  const std::vector<Keypoints2D> people = {Figure(-0.3, 0.1), Figure(0.3, 0.1)};
  EXPECT_EQ(tracker.Update(people, std::vector<int>{5, 5}), (std::vector<int>{0, 1}));
  EXPECT_EQ(tracker.tracks()[0].detector_id, -1);
  EXPECT_EQ(tracker.Update(std::vector<Keypoints2D>{people[1], people[0]}, std::vector<int>{5, 5}), (std::vector<int>{1, 0}))
      << "matched by distance instead";
}

TEST(Tracker, DoesNotTrackADetectionWithTooFewVisiblePoints) {
  Tracker tracker{TrackerOptions{}};
  Keypoints2D sparse = Figure(0, 0.1);
  for (int p = 4; p < keypoints::kBodyPoints; ++p) sparse.Hide(p);  // 4 points left, 5 needed
  EXPECT_EQ(tracker.Update(std::vector<Keypoints2D>{sparse, Figure(0.4, 0.1)}), (std::vector<int>{-1, 0}));
}

TEST(Tracker, ConfirmsATrackOnlyAfterTheMinimumNumberOfFrames) {
  TrackerOptions options;
  options.min_track_frames = 3;
  Tracker tracker(options);
  tracker.Update(std::vector<Keypoints2D>{Figure(0, 0.1)});
  tracker.Update(std::vector<Keypoints2D>{Figure(0, 0.1)});
  EXPECT_FALSE(tracker.confirmed(0));
  tracker.Update(std::vector<Keypoints2D>{Figure(0, 0.1)});
  EXPECT_TRUE(tracker.confirmed(0));
}

TEST(Tracker, MainPerformerIsTheLargestMostCentralPersonAtTheStartAndIsKept) {
  Tracker tracker{TrackerOptions{}};
  std::mt19937_64 rng(6);
  // Person 1 is nearer (larger) and central; person 0 small, off to the side.
  UpdateShuffled(&tracker, {Figure(-0.5, 0.1, 0.06), Figure(0.05, 0.1, 0.12)}, &rng);
  const int main = tracker.main_track();
  EXPECT_EQ(main, tracker.Update(std::vector<Keypoints2D>{Figure(0.05, 0.1, 0.12), Figure(-0.5, 0.1, 0.06)})[0]);
  // A third, even larger and more central person walks in: the main performer stays.
  for (int f = 0; f < 20; ++f) {
    UpdateShuffled(&tracker, {Figure(-0.5, 0.1, 0.06), Figure(0.05, 0.1, 0.12), Figure(0.5 - 0.02 * f, 0.1, 0.2)},
                   &rng);
    ASSERT_EQ(tracker.main_track(), main) << "frame " << f;
  }
}

TEST(Tracker, ChoosesANewMainPerformerOnlyWhenTheTrackOfTheOldOneEnds) {
  TrackerOptions options;
  options.max_gap_frames = 3;
  Tracker tracker(options);
  tracker.Update(std::vector<Keypoints2D>{Figure(0, 0.1, 0.12), Figure(0.5, 0.1, 0.06)});
  EXPECT_EQ(tracker.main_track(), 0);
  for (int f = 1; f <= 4; ++f) {
    tracker.Update(std::vector<Keypoints2D>{Figure(0.5, 0.1, 0.06)});  // main unseen
    EXPECT_EQ(tracker.main_track(), 0) << "frame " << f << ": 3 unseen frames are bridged";
  }
  tracker.Update(std::vector<Keypoints2D>{Figure(0.5, 0.1, 0.06)});  // after 4 unseen frames its track has ended
  EXPECT_EQ(tracker.main_track(), 1);
}

TEST(Tracker, HandsTheMainOverWhenTheOnlyPersonInViewJumps) {
  Tracker tracker{TrackerOptions{}};
  tracker.Update(std::vector<Keypoints2D>{Figure(-0.5, 0.1)});
  EXPECT_EQ(tracker.Update(std::vector<Keypoints2D>{Figure(0.5, 0.1)}), std::vector<int>{1}) << "a new track";
  EXPECT_EQ(tracker.main_track(), 1) << "nobody else was in view: the single-person output follows";
}

TEST(MainPersonScore, PrefersLargerThenMoreCentralPeople) {
  EXPECT_GT(MainPersonScore(Figure(0, 0, 0.2)), MainPersonScore(Figure(0, 0, 0.1)));
  EXPECT_GT(MainPersonScore(Figure(0.1, 0, 0.1)), MainPersonScore(Figure(0.6, 0, 0.1)));
}

TEST(ValidateTrackerOptions, NamesTheBadField) {
  EXPECT_TRUE(ValidateTrackerOptions(TrackerOptions{}).ok());
  TrackerOptions o;
  o.max_cost = 0;
  EXPECT_NE(ValidateTrackerOptions(o).message().find("max_cost"), std::string::npos);
  o = TrackerOptions{};
  o.max_gap_frames = -1;
  EXPECT_NE(ValidateTrackerOptions(o).message().find("max_gap_frames"), std::string::npos);
  o = TrackerOptions{};
  o.min_track_frames = 0;
  EXPECT_NE(ValidateTrackerOptions(o).message().find("min_track_frames"), std::string::npos);
  o = TrackerOptions{};
  o.min_points = 26;
  EXPECT_NE(ValidateTrackerOptions(o).message().find("min_points"), std::string::npos);
}

}  // namespace
}  // namespace mocapnet
