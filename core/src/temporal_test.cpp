#include "mocapnet/temporal.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "test_models.h"

namespace mocapnet {
namespace {

using testing_models::SmallModel;
using testing_models::WalkKeypoints;
using testing_models::Estimated;

constexpr double kFps = 30;
constexpr double kDt = 1.0 / kFps;
constexpr OneEuroParameters kParameters{1.0, 0.02, 1.0};

TEST(OneEuroFilter, ConvergesOnAConstantAndRejectsItsNoise) {
  OneEuroFilter f(kParameters);
  f.Next(0.0, kDt);
  double y = 0;
  for (int i = 0; i < 90; ++i) y = f.Next(10.0, kDt);
  EXPECT_NEAR(y, 10.0, 1e-3);

  OneEuroFilter noisy(kParameters);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 1.0);
  double sum_sq = 0;
  int n = 0;
  for (int i = 0; i < 300; ++i) {
    const double out = noisy.Next(10.0 + noise(rng), kDt);
    if (i >= 60) sum_sq += (out - 10.0) * (out - 10.0), ++n;
  }
  EXPECT_LT(std::sqrt(sum_sq / n), 0.5);  // the input's deviation is 1
}

TEST(OneEuroFilter, FollowsAStepWithBoundedLagAndNoOvershoot) {
  OneEuroFilter f(kParameters);
  for (int i = 0; i < 30; ++i) f.Next(0.0, kDt);
  int frames_to_90 = -1;
  for (int i = 0; i < 60; ++i) {
    const double y = f.Next(100.0, kDt);
    EXPECT_LE(y, 100.0);
    if (frames_to_90 < 0 && y >= 90.0) frames_to_90 = i + 1;
  }
  EXPECT_GT(frames_to_90, 0);
  EXPECT_LE(frames_to_90, 4);  // a fast move is followed within 4 frames
  // Without the speed term the same cutoff lags far more.
  OneEuroFilter slow({kParameters.min_cutoff, 0.0, kParameters.d_cutoff});
  for (int i = 0; i < 30; ++i) slow.Next(0.0, kDt);
  int slow_frames = 0;
  while (slow.Next(100.0, kDt) < 90.0) ++slow_frames;
  EXPECT_GT(slow_frames, 2 * frames_to_90);
}

TEST(AngleFilter, CrossesTheWrapTheShortWay) {
  AngleFilter f(kParameters);
  for (double a : {170.0, 175.0, 179.0, -179.0, -175.0, -170.0, -179.0, 179.0, 178.0, -178.0}) {
    const double y = f.Next(a, kDt);
    EXPECT_GT(std::fabs(y), 165.0) << "input " << a << " output " << y;
    EXPECT_LE(y, 180.0);
    EXPECT_GT(y, -180.0);
  }
  // Many turns: the output stays wrapped and tracks the input.
  AngleFilter turning(kParameters);
  double y = 0;
  for (int i = 0; i < 3000; ++i) y = turning.Next(std::remainder(10.0 * i, 360.0), kDt);
  EXPECT_LT(std::fabs(std::remainder(y - 10.0 * 2999, 360.0)), 30.0);
}

std::vector<Estimator::Heading> Headings(std::initializer_list<double> degrees) {
  std::vector<Estimator::Heading> h;
  for (double d : degrees) h.push_back({FrameResult::kOk, static_cast<float>(d)});
  return h;
}

std::vector<int> Classes(SequenceFilter* f, const std::vector<Estimator::Heading>& h) {
  std::vector<int> c(h.size());
  f->ChooseClasses(h, c);
  return c;
}

TEST(SequenceFilter, HysteresisHoldsTheClassNearTheBoundaryAndSwitchesBeyondIt) {
  const auto model = SmallModel();  // B: [-90, 90], C: centred on 180
  TemporalOptions o;
  o.hysteresis_degrees = 20;
  o.hysteresis_frames = 4;
  SequenceFilter f = std::move(SequenceFilter::Create(o, kFps, *model).value());
  // Side-on, wobbling around the boundary within the margin: stays B.
  EXPECT_EQ(Classes(&f, Headings({60, 80, 100, 85, 105, 95, 80, 108, 70, 100, 89})),
            std::vector<int>(11, 0));
  // Clearly beyond the margin: switches at once.
  EXPECT_EQ(Classes(&f, Headings({130, 150})), (std::vector<int>{1, 1}));
  // Outside by less than the margin for 4 consecutive frames: switches on the fourth.
  EXPECT_EQ(Classes(&f, Headings({80, 85, 75, 88, 100})), (std::vector<int>{1, 1, 1, 0, 0}));
  // A frame that cannot be estimated neither counts nor resets the run.
  std::vector<Estimator::Heading> gap = Headings({110, 0, 110, 110, 110});
  gap[1].result = FrameResult::kTooFewPoints;
  EXPECT_EQ(Classes(&f, gap), (std::vector<int>{0, -1, 0, 1, 1}));  // the run began with the 100 above

  // Without hysteresis every frame takes its own class.
  TemporalOptions none = o;
  none.hysteresis_degrees = 0;
  none.hysteresis_frames = 1;
  SequenceFilter per_frame = std::move(SequenceFilter::Create(none, kFps, *model).value());
  EXPECT_EQ(Classes(&per_frame, Headings({80, 100, 85, 95, -170})), (std::vector<int>{0, 1, 0, 1, 1}));
}


TEST(SequenceFilter, HoldsMissingFramesAndDoesNotDependOnChunking) {
  const auto model = SmallModel();
  TemporalOptions o;
  std::vector<PoseEstimate> frames = {PoseEstimate{}, Estimated(10), Estimated(12), PoseEstimate{},
                                      PoseEstimate{}, Estimated(20), Estimated(21)};
  std::vector<PoseEstimate> whole = frames, chunked = frames;
  SequenceFilter a = std::move(SequenceFilter::Create(o, kFps, *model).value());
  a.Filter(whole);
  SequenceFilter b = std::move(SequenceFilter::Create(o, kFps, *model).value());
  for (size_t i = 0; i < chunked.size(); i += 2) b.Filter(std::span(chunked).subspan(i, std::min<size_t>(2, chunked.size() - i)));
  EXPECT_EQ(whole[0].result, FrameResult::kTooFewPoints);  // nothing to hold yet
  EXPECT_EQ(whole[0].channels, frames[0].channels);
  EXPECT_EQ(whole[1].channels[50], 10.0);  // the first estimate passes unchanged
  EXPECT_GT(whole[2].channels[50], 10.0);
  EXPECT_LT(whole[2].channels[50], 12.0);  // smoothed
  for (int i : {3, 4}) {
    EXPECT_EQ(whole[i].result, FrameResult::kFilled);
    EXPECT_EQ(whole[i].channels, whole[2].channels) << i;  // held
  }
  EXPECT_GT(whole[5].channels[50], whole[2].channels[50]);
  for (size_t i = 0; i < whole.size(); ++i) {
    EXPECT_EQ(whole[i].channels, chunked[i].channels) << i;
    EXPECT_EQ(whole[i].result, chunked[i].result) << i;
  }

  // Filter off: estimates pass unchanged, missing frames are still held.
  o.filter = FilterMode::kOff;
  std::vector<PoseEstimate> off = frames;
  SequenceFilter c = std::move(SequenceFilter::Create(o, kFps, *model).value());
  c.Filter(off);
  EXPECT_EQ(off[2].channels[50], 12.0);
  EXPECT_EQ(off[4].channels[50], 12.0);
  EXPECT_EQ(off[4].result, FrameResult::kFilled);
}

TEST(SmoothOffline, ASymmetricBumpStaysCentredWhileTheCausalFilterLags) {
  const int n = 61, centre = 30, channel = 50;  // a rotation channel
  std::vector<PoseEstimate> bump(n);
  for (int i = 0; i < n; ++i) bump[i] = Estimated(0), bump[i].channels[channel] = 60.0 * std::exp(-0.02 * (i - centre) * (i - centre));
  TemporalOptions o;
  std::vector<PoseEstimate> offline = bump, causal = bump;
  SmoothOffline(o, kFps, offline);
  const auto model = SmallModel();
  SequenceFilter f = std::move(SequenceFilter::Create(o, kFps, *model).value());
  f.Filter(causal);
  auto peak = [&](const std::vector<PoseEstimate>& v) {
    int best = 0;
    for (int i = 0; i < n; ++i) best = v[i].channels[channel] > v[best].channels[channel] ? i : best;
    return best;
  };
  EXPECT_EQ(peak(offline), centre);
  for (int k = 1; k <= centre; ++k) {
    EXPECT_NEAR(offline[centre - k].channels[channel], offline[centre + k].channels[channel], 1e-9) << k;
  }
  EXPECT_GT(peak(causal), centre);
  EXPECT_LT(offline[centre].channels[channel], 60.0);  // it does smooth
}

TEST(SmoothOffline, InterpolatesMissingFramesTheShortWayAndHoldsTheEnds) {
  TemporalOptions sharp;  // a cutoff far above the frame rate: no smoothing to speak of
  sharp.angles = {1000, 0, 1000};
  sharp.position = {1000, 0, 1000};
  std::vector<PoseEstimate> v = {PoseEstimate{}, Estimated(170), PoseEstimate{}, PoseEstimate{}, Estimated(-160),
                                 PoseEstimate{}};
  v[1].channels[0] = 1000;  // root Xposition, mm
  v[4].channels[0] = 1300;
  SmoothOffline(sharp, kFps, v);
  const double expected[] = {170, 170, 180, -170, -160, -160};
  const double expected_x[] = {1000, 1000, 1100, 1200, 1300, 1300};
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(std::remainder(v[i].channels[50] - expected[i], 360.0), 0.0, 0.5) << i;
    EXPECT_NEAR(v[i].channels[0], expected_x[i], 2.0) << i;
  }
  EXPECT_EQ(v[0].result, FrameResult::kFilled);
  EXPECT_EQ(v[1].result, FrameResult::kOk);
  EXPECT_EQ(v[2].result, FrameResult::kFilled);
  std::vector<PoseEstimate> nothing(3);
  SmoothOffline(sharp, kFps, nothing);
  EXPECT_EQ(nothing[1].result, FrameResult::kTooFewPoints);
}

TEST(TemporalOptions, ValidatesNamingTheFieldAndRoundTripsItsDescription) {
  TemporalOptions o;
  EXPECT_TRUE(ValidateTemporalOptions(o).ok());
  o.angles.min_cutoff = -1;
  const Status bad = ValidateTemporalOptions(o);
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(bad.message().rfind("filter.min_cutoff must be > 0", 0), 0u) << bad.message();

  TemporalOptions set;
  EXPECT_TRUE(SetTemporalOption("filter", "offline", &set).ok());
  EXPECT_EQ(set.filter, FilterMode::kOffline);
  EXPECT_TRUE(SetTemporalOption("hysteresis.frames", "3", &set).ok());
  EXPECT_EQ(set.hysteresis_frames, 3);
  EXPECT_TRUE(SetTemporalOption("filter.position_beta", "0.25", &set).ok());
  EXPECT_EQ(set.position.beta, 0.25);
  for (auto [field, value] : std::vector<std::pair<const char*, const char*>>{
           {"filter", "smooth"}, {"filter.beta", "-0.1"}, {"filter.beta", "0.1x"}, {"hysteresis.frames", "2.5"},
           {"hysteresis.degrees", "nan"}, {"filter.gain", "1"}}) {
    const TemporalOptions before = set;
    const Status s = SetTemporalOption(field, value, &set);
    EXPECT_FALSE(s.ok()) << field << "=" << value;
    EXPECT_NE(s.message().find(field), std::string::npos) << s.message();
    EXPECT_EQ(DescribeTemporalOptions(before), DescribeTemporalOptions(set));
  }

  const std::string line = DescribeTemporalOptions(set);
  EXPECT_EQ(line.find('\n'), std::string::npos);
  TemporalOptions parsed;
  for (std::string_view field : TemporalOptionFields()) {
    const std::string key = std::string(field) + "=";
    const size_t at = line.find(" " + key) != std::string::npos ? line.find(" " + key) + 1 : line.find(key);
    ASSERT_NE(at, std::string::npos) << field;
    const size_t end = line.find(' ', at);
    const std::string value = line.substr(at + key.size(), end == std::string::npos ? std::string::npos : end - at - key.size());
    ASSERT_TRUE(SetTemporalOption(field, value, &parsed).ok()) << field << "=" << value;
  }
  EXPECT_EQ(DescribeTemporalOptions(parsed), line);
  EXPECT_FALSE(SequenceFilter::Create(set, 0.0, *SmallModel()).ok());
}

TEST(Estimator, ForcingTheChosenClassChangesNothingAndBatchEqualsSingle) {
  const Estimator estimator(SmallModel());
  const std::vector<Keypoints2D> frames = WalkKeypoints(30);
  Estimator::Workspace ws;
  std::vector<PoseEstimate> unforced(frames.size()), forced(frames.size()), other(frames.size());
  estimator.Estimate(frames, unforced, &ws);
  std::vector<Estimator::Heading> headings(frames.size());
  estimator.EstimateHeadings(frames, headings, &ws);
  std::vector<int> chosen, flipped, mixed;
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(headings[i].result, FrameResult::kOk);
    EXPECT_EQ(headings[i].degrees, unforced[i].heading_degrees) << i;
    chosen.push_back(unforced[i].class_index);
    flipped.push_back(1 - unforced[i].class_index);
    mixed.push_back(i % 3 == 0 ? -1 : flipped.back());
  }
  estimator.Estimate(frames, forced, &ws, chosen);
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(forced[i].class_index, unforced[i].class_index);
    EXPECT_EQ(forced[i].heading_degrees, unforced[i].heading_degrees);
    for (int c = 0; c < canonical::kChannelCount; ++c) ASSERT_EQ(forced[i].channels[c], unforced[i].channels[c]) << i;
  }
  // Forcing the other class does change the result, and batches still equal single frames.
  estimator.Estimate(frames, other, &ws, mixed);
  int changed = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(other[i].class_index, i % 3 == 0 ? unforced[i].class_index : flipped[i]);
    PoseEstimate one;
    estimator.Estimate(std::span(&frames[i], 1), std::span(&one, 1), &ws, std::span(&mixed[i], 1));
    EXPECT_EQ(one.class_index, other[i].class_index);
    for (int c = 0; c < canonical::kChannelCount; ++c) ASSERT_EQ(one.channels[c], other[i].channels[c]) << i;
    changed += other[i].channels != unforced[i].channels;
  }
  EXPECT_GT(changed, 0);
}

}  // namespace
}  // namespace mocapnet
