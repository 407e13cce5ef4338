#include "mocapnet/multi_person.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "mocapnet/armature.h"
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
  EXPECT_EQ(tracked->main_frames.source.size(), 40u);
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
  const PersonFrames& frames = tracked->track_frames[right];
  ASSERT_EQ(frames.source.size(), 30u);
  EXPECT_EQ(std::count(frames.source.begin(), frames.source.end(), -1), 5);
  EXPECT_EQ(frames.source[10], -1);
  EXPECT_EQ(frames.points.size(), 25u);
}

// The frames of `people` [from, to), frame numbers left out.
PeopleFrames FramesBetween(const PeopleFrames& people, int from, int to) {
  PeopleFrames out;
  out.points.assign(people.points.begin() + from, people.points.begin() + to);
  out.detector_ids.assign(people.detector_ids.begin() + from, people.detector_ids.begin() + to);
  return out;
}

// `share` appended to `all`, its points renumbered after all's.
void Concatenate(const PersonShare& share, PersonFrames* all) {
  const int offset = static_cast<int>(all->points.size());
  all->points.insert(all->points.end(), share.frames.points.begin(), share.frames.points.end());
  for (int s : share.frames.source) all->source.push_back(s < 0 ? -1 : s + offset);
}

void ExpectSameFrames(const PersonFrames& a, const PersonFrames& b, const std::string& who) {
  EXPECT_EQ(a.source, b.source) << who;
  ASSERT_EQ(a.points.size(), b.points.size()) << who;
  for (size_t k = 0; k < a.points.size(); ++k) EXPECT_EQ(a.points[k].xyv, b.points[k].xyv) << who << " point " << k;
}

TEST(PeopleTracking, FramesAppendedInPiecesGiveTheWholeSequencesOutputs) {
  const TwoPeople scene = MakeTwoPeople(40, false);  // the right person is away for frames 10-14
  const Result<PeopleFrames> people = MapPeopleJob{scene.frames, kCamera, 0.1f, "scene", {}}.Run();
  ASSERT_TRUE(people.ok());
  const Result<TrackedSequence> whole = TrackSequence(*people, TrackerOptions{});
  ASSERT_TRUE(whole.ok());
  Result<PeopleTracking> tracking = PeopleTracking::Create(TrackerOptions{});
  ASSERT_TRUE(tracking.ok());
  PersonFrames main;
  std::vector<PersonFrames> tracks(whole->tracks.size());
  int gaps = 0;
  const int cuts[] = {0, 7, 12, 13, 40};  // one piece ends inside the absence, one frame alone
  for (size_t c = 0; c + 1 < std::size(cuts); ++c) {
    Result<TrackedFrames> piece = tracking->Append(FramesBetween(*people, cuts[c], cuts[c + 1]));
    ASSERT_TRUE(piece.ok()) << piece.status().message();
    ASSERT_EQ(piece->main.size(), static_cast<size_t>(cuts[c + 1] - cuts[c]));
    EXPECT_EQ(piece->main_share.frame_of.front(), cuts[c]) << "frames are counted from the first append";
    Concatenate(piece->main_share, &main);
    for (const PersonShare& share : piece->shares) {
      Concatenate(share, &tracks.at(share.track));
      gaps += static_cast<int>(std::count(share.shown.begin(), share.shown.end(), false));
    }
  }
  ExpectSameFrames(main, whole->main_frames, "the main performer");
  for (size_t t = 0; t < tracks.size(); ++t) ExpectSameFrames(tracks[t], whole->track_frames[t], "track " + std::to_string(t));
  EXPECT_EQ(gaps, 5) << "the absence, given once the person is back";
  EXPECT_EQ(tracking->first_main(), whole->first_main);
  EXPECT_EQ(tracking->tracker().frames(), 40);
}

TEST(PeopleTracking, RefusesBadOptionsAndFramesOfMismatchedSizesChangingNothing) {
  TrackerOptions bad;
  bad.max_cost = 0;
  const Result<PeopleTracking> refused = PeopleTracking::Create(bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("max_cost"), std::string::npos) << refused.status().message();
  const Result<PeopleFrames> people = MapPeopleJob{MakeTwoPeople(3, false).frames, kCamera, 0.1f, "scene", {}}.Run();
  ASSERT_TRUE(people.ok());
  Result<PeopleTracking> tracking = PeopleTracking::Create(TrackerOptions{});
  ASSERT_TRUE(tracking.ok());
  PeopleFrames short_ids = *people;
  short_ids.detector_ids[2].pop_back();
  const Result<TrackedFrames> mismatched = tracking->Append(short_ids);
  ASSERT_FALSE(mismatched.ok());
  EXPECT_NE(mismatched.status().message().find("frame 2 has 2 detections and 1 detector ids"), std::string::npos)
      << mismatched.status().message();
  EXPECT_EQ(tracking->tracker().frames(), 0) << "no frame of the refused append was tracked";
  short_ids.detector_ids.pop_back();
  EXPECT_FALSE(tracking->Append(short_ids).ok());
  EXPECT_TRUE(tracking->Append(*people).ok());
}

TEST(EstimateSequences, GivesEveryPersonTheMotionOfConvertingThemAlone) {
  const TwoPeople scene = MakeTwoPeople(300, false);  // more frames than one batch
  Result<TrackedSequence> tracked = TrackSequence(scene.frames, kCamera, 0.1f, TrackerOptions{}, "scene");
  ASSERT_TRUE(tracked.ok());
  const Estimator estimator(testing_models::SmallModel());
  TemporalOptions options;
  options.filter = FilterMode::kOffline;
  const std::vector<PersonFrames> both = {tracked->track_frames[0], tracked->track_frames[1]};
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

// Frames [from, to) of a person's input, its points renumbered from 0.
PersonFrames Slice(const PersonFrames& all, size_t from, size_t to) {
  PersonFrames out;
  for (size_t f = from; f < to; ++f) {
    const int s = all.source[f];
    out.source.push_back(s < 0 ? -1 : static_cast<int>(out.points.size()));
    if (s >= 0) out.points.push_back(all.points[s]);
  }
  return out;
}

// Body rotations free within +-150 degrees, the rest fixed: a refiner for the small model.
std::shared_ptr<const Refiner> BodyRefiner() {
  ChannelLimits limits;
  const Armature& a = CanonicalArmature();
  for (const char* name : {"hip", "abdomen", "chest", "neck", "rShldr", "rForeArm", "lShldr", "lForeArm", "rThigh",
                           "rShin", "lThigh", "lShin"}) {
    const int j = a.FindJoint(name);
    for (int k = a.first_channel[j]; k < a.first_channel[j] + a.channel_counts[j]; ++k) {
      if (IsRotation(a.channel_types[k])) limits.lower[k] = -150, limits.upper[k] = 150;
    }
  }
  RefineOptions options;
  options.enabled = true;
  return *Refiner::Create(options, limits);
}

TEST(MapPeopleJob, MapsEveryPersonAndNamesABadOneByItsFrameAndIndex) {
  TwoPeople scene = MakeTwoPeople(6, true);
  Result<PeopleFrames> people = MapPeopleJob{scene.frames, kCamera, 0.1f, "clip", {}}.Run();
  ASSERT_TRUE(people.ok()) << people.status().message();
  ASSERT_EQ(people->frames(), 6);
  EXPECT_EQ(people->frame_numbers[5], 105);
  EXPECT_EQ(people->points[2].size(), scene.frames[2].people.size());
  EXPECT_EQ(people->detector_ids[2][1], scene.frames[2].people[1].detector_id);
  scene.frames[4].people[0].body[3] = std::nanf("");
  Result<PeopleFrames> bad = MapPeopleJob{scene.frames, kCamera, 0.1f, "clip", {}}.Run();
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("clip frame 104 person 0"), std::string::npos) << bad.status().message();
  const auto name = [](size_t frame, size_t person) { return "frames[" + std::to_string(frame) + "] #" + std::to_string(person); };
  bad = MapPeopleJob{scene.frames, kCamera, 0.1f, "clip", name}.Run();
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("frames[4] #0"), std::string::npos) << bad.status().message();
}

TEST(MapPeopleJob, RefusesAFrameOfMorePeopleThanTheLimitNamingItAndTheCount) {
  std::vector<KeypointFrame> frames = MakeTwoPeople(3, false).frames;
  while (frames[1].people.size() < static_cast<size_t>(kMaxPeoplePerFrame)) frames[1].people.push_back(frames[1].people[0]);
  EXPECT_TRUE(MapPeopleJob({frames, kCamera, 0.1f, "clip", {}}).Run().ok()) << "at the limit";
  frames[1].people.push_back(frames[1].people[0]);
  const Result<PeopleFrames> refused = MapPeopleJob{frames, kCamera, 0.1f, "clip", {}}.Run();
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().message(), "clip frame 101 has 17 people; at most 16 per frame");
}

TEST(MapPeopleJob, RefusesABadCameraOrThresholdBeforeAnyFrame) {
  const std::vector<KeypointFrame> none(3);  // frames without people: nothing else would look at the camera
  Camera broken = kCamera;
  broken.fx = 0;
  Result<PeopleFrames> r = MapPeopleJob{none, broken, 0.1f, "clip", {}}.Run();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("clip: camera"), std::string::npos) << r.status().message();
  r = MapPeopleJob{none, kCamera, 0.0f, "clip", {}}.Run();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("clip: confidence threshold"), std::string::npos) << r.status().message();
  EXPECT_TRUE(MapPeopleJob({none, kCamera, 1.0f, "clip", {}}).Run().ok());
}

TEST(AppendSequencesJob, FramesAppendedInPiecesGiveTheMotionOfOneAppend) {
  const TwoPeople scene = MakeTwoPeople(60, false);
  Result<TrackedSequence> tracked = TrackSequence(scene.frames, kCamera, 0.1f, TrackerOptions{}, "scene");
  ASSERT_TRUE(tracked.ok());
  const std::vector<PersonFrames> both = {tracked->track_frames[0], tracked->track_frames[1]};
  const Estimator estimator(testing_models::SmallModel());
  const std::shared_ptr<const Refiner> refiner = BodyRefiner();
  TemporalOptions options;
  options.filter = FilterMode::kCausal;
  auto fresh = [&] {
    std::vector<PersonSequence> out;
    for (int k = 0; k < 2; ++k) out.push_back(*PersonSequence::Create(options, 30, estimator.model()));
    return out;
  };
  auto run = [&](std::vector<PersonSequence>& people, std::span<const PersonFrames> frames,
                 std::vector<std::vector<double>>* rows) {
    LocalSequenceEstimator local(estimator);
    std::vector<PersonSequence*> each = {&people[0], &people[1]};
    AppendSequencesJob job;
    job.estimator = &local;
    job.frames = frames;
    job.people = each;
    job.refiner = refiner.get();
    job.camera = kCamera;
    job.on_frame = [&](size_t k, size_t, const PoseEstimate&, bool, const std::array<double, canonical::kChannelCount>* pose) {
      rows[k].push_back(pose ? std::vector<double>(pose->begin(), pose->end()) : std::vector<double>());
    };
    return job.Run();
  };
  std::vector<PersonSequence> whole = fresh(), pieces = fresh();
  std::vector<std::vector<double>> whole_rows[2], piece_rows[2];
  ASSERT_TRUE(run(whole, both, whole_rows).ok());
  const size_t cuts[] = {0, 7, 20, 21, 40};
  for (size_t c = 0; c < std::size(cuts); ++c) {
    std::vector<PersonFrames> chunk;
    for (const PersonFrames& p : both) chunk.push_back(Slice(p, std::min(cuts[c], p.source.size()),
                                                            c + 1 < std::size(cuts) ? std::min(cuts[c + 1], p.source.size()) : p.source.size()));
    const Status s = run(pieces, chunk, piece_rows);
    ASSERT_TRUE(s.ok()) << s.message();
  }
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(piece_rows[k], whole_rows[k]) << "person " << k << ": the live rows";
    EXPECT_EQ(pieces[k].motion.Finish().frames, whole[k].motion.Finish().frames) << "person " << k;
  }
  EXPECT_NE(whole[0].motion.Finish().frames, whole[1].motion.Finish().frames) << "two people, two motions";
}

TEST(AppendSequencesJob, EstimatesEachPersonsProportionsOnceFromItsFirstFrames) {
  const PersonFrames walk = TrackSequence(MakeTwoPeople(30, true).frames, kCamera, 0.1f, TrackerOptions{}, "s")->main_frames;
  const Estimator estimator(testing_models::SmallModel());
  const std::shared_ptr<const Refiner> refiner = BodyRefiner();
  LocalSequenceEstimator local(estimator);
  PersonSequence person = *PersonSequence::Create(TemporalOptions{}, 30, estimator.model());
  PersonSequence* const each = &person;
  const PersonFrames first = Slice(walk, 0, 20), rest = Slice(walk, 20, 30);
  AppendSequencesJob job;
  job.estimator = &local;
  job.frames = {&first, 1};
  job.people = {&each, 1};
  job.refiner = refiner.get();
  job.camera = kCamera;
  job.estimate_proportions = true;
  ASSERT_TRUE(job.Run().ok());
  ASSERT_TRUE(person.fit.has_value());
  EXPECT_EQ(person.fit->frames, 20) << "every frame of the first append";
  ASSERT_TRUE(person.own);
  const std::shared_ptr<const Refiner> own = person.own;
  job.frames = {&rest, 1};
  ASSERT_TRUE(job.Run().ok());
  EXPECT_EQ(person.own, own) << "kept for the later frames";
  EXPECT_EQ(person.fit->frames, 20);
  EXPECT_EQ(person.motion.frames(), 30);
}

TEST(AppendSequencesJob, RefusesInputsThatBreakItsContract) {
  const Estimator estimator(testing_models::SmallModel());
  LocalSequenceEstimator local(estimator);
  PersonSequence person = *PersonSequence::Create(TemporalOptions{}, 30, estimator.model());
  PersonSequence* twice[] = {&person, &person};
  const std::vector<Keypoints2D> walk = testing_models::WalkKeypoints(2);
  const PersonFrames good{walk, {0, -1, 1}};
  const PersonFrames pair[] = {good, good};
  auto refused = [&](AppendSequencesJob job, const std::string& says) {
    const Status s = job.Run();
    EXPECT_FALSE(s.ok()) << says;
    EXPECT_NE(s.message().find(says), std::string::npos) << s.message();
  };
  PersonSequence* one = &person;
  AppendSequencesJob job;
  job.frames = {&good, 1};
  job.people = {&one, 1};
  refused(job, "no estimator");
  job.estimator = &local;
  job.estimate_proportions = true;
  refused(job, "needs a refiner");
  job.estimate_proportions = false;
  job.people = twice;
  job.frames = pair;
  refused(job, "person 1 has the sequence of an earlier person");
  const PersonFrames skips{walk, {1, 0}}, unshown{walk, {0, -1}};
  job.people = {&one, 1};
  job.frames = {&skips, 1};
  refused(job, "person 0 frame 0 shows point 1, expected -1 or 0");
  job.frames = {&unshown, 1};
  refused(job, "person 0 has 2 points, 1 of them shown");
  EXPECT_EQ(person.motion.frames(), 0) << "nothing appended by a refused job";
  job.frames = {&good, 1};
  EXPECT_TRUE(job.Run().ok());
  EXPECT_EQ(person.motion.frames(), 3);
}

}  // namespace
}  // namespace mocapnet
