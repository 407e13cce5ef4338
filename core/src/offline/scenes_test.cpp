#include "mocapnet/offline/scenes.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "mocapnet/offline/procedural.h"
#include "../test_models.h"

namespace mocapnet {
namespace {

TEST(RenderScene, ReportsEveryPerformerInShuffledOrderWithTheirTruth) {
  const PoseLibrary library = ProceduralWalkLibrary(40);
  SceneOptions options;
  options.frames = 30;
  options.detector_ids = true;
  Result<Scene> scene = RenderScene(library, {0, 0, 0}, options);
  ASSERT_TRUE(scene.ok()) << scene.status().message();
  ASSERT_EQ(scene->frames.size(), 30u);
  ASSERT_EQ(scene->truth.size(), 3u);
  bool reordered = false;
  for (size_t f = 0; f < scene->frames.size(); ++f) {
    std::vector<int> who = scene->performer[f];
    ASSERT_EQ(who.size(), 3u) << "apart: nobody hides anybody";
    reordered = reordered || !std::is_sorted(who.begin(), who.end());
    for (size_t d = 0; d < who.size(); ++d) EXPECT_EQ(scene->frames[f].people[d].detector_id, 100 + who[d]);
    std::sort(who.begin(), who.end());
    EXPECT_EQ(who, (std::vector<int>{0, 1, 2}));
  }
  EXPECT_TRUE(reordered) << "the detector order is shuffled";
}

TEST(RenderScene, TheNearerPerformerHidesTheOtherWhereTheyCross) {
  const PoseLibrary library = ProceduralWalkLibrary(40);
  SceneOptions options;
  options.layout = SceneLayout::kCrossing;
  options.frames = 61;
  options.shuffle = false;
  Result<Scene> scene = RenderScene(library, {0, 0}, options);
  ASSERT_TRUE(scene.ok());
  auto visible_of = [&](int f, int performer) {
    for (size_t d = 0; d < scene->performer[f].size(); ++d) {
      if (scene->performer[f][d] != performer) continue;
      int n = 0;
      for (size_t c = 2; c < scene->frames[f].people[d].body.size(); c += 3) n += scene->frames[f].people[d].body[c] > 0;
      return n;
    }
    return 0;  // not reported
  };
  EXPECT_LT(visible_of(30, 1), visible_of(0, 1)) << "performer 1 (farther) is behind performer 0 mid-scene";
  EXPECT_GT(visible_of(30, 0), 15) << "performer 0 is in front: only its self-occlusion hides points";
}

TEST(RenderScene, RefusesBadPerformerCountsAndClips) {
  const PoseLibrary library = ProceduralWalkLibrary(10);
  EXPECT_FALSE(RenderScene(library, {}, SceneOptions{}).ok());
  EXPECT_FALSE(RenderScene(library, {0, 0, 0, 0}, SceneOptions{}).ok());
  EXPECT_FALSE(RenderScene(library, {0, 1}, SceneOptions{}).ok());
}

TEST(EvaluateScene, PerformersApartKeepTheirIdentityAndTheAccuracyOfConvertingThemAlone) {
  const PoseLibrary library = ProceduralWalkLibrary(40);
  const Estimator estimator(testing_models::SmallModel());
  for (bool ids : {false, true}) {
    SceneOptions options;
    options.frames = 40;
    options.detector_ids = ids;
    Result<Scene> scene = RenderScene(library, {0, 0}, options);
    ASSERT_TRUE(scene.ok());
    TemporalOptions temporal;
    temporal.filter = FilterMode::kOffline;
    Result<SceneScores> scores = EvaluateScene(estimator, *scene, temporal, TrackerOptions{}, 30);
    ASSERT_TRUE(scores.ok()) << scores.status().message();
    EXPECT_EQ(scores->main_switches, 0);
    EXPECT_EQ(scores->main_frames, 40);
    for (const PerformerScores& p : scores->performers) {
      EXPECT_EQ(p.detected, 40);
      EXPECT_EQ(p.switches, 0);
      EXPECT_EQ(p.uncovered, 0);
      EXPECT_GT(p.mpjpe_pa, 0);
      EXPECT_EQ(p.mpjpe_pa, p.alone_mpjpe_pa) << "a perfectly tracked person converts as if alone";
      EXPECT_EQ(p.mpjpe_pa, p.unoccluded_mpjpe_pa) << "nobody hides anybody";
    }
    EXPECT_NE(FormatSceneMarkdown({*scores}).find("| identity switches |"), std::string::npos);
  }
}

}  // namespace
}  // namespace mocapnet
