#include "mocapnet/refine.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "mocapnet/kinematics.h"

namespace mocapnet {
namespace {

// The joints whose rotations vary in the training motion (models/README.md).
const char* const kBodyJoints[] = {"hip",    "abdomen", "chest",  "neck",     "head",  "rShldr",
                                   "rForeArm", "rHand", "lShldr", "lForeArm", "lHand", "rThigh",
                                   "rShin",  "rFoot",   "lThigh", "lShin",    "lFoot"};

// Body rotations free within +-limit degrees, every other rotation fixed.
ChannelLimits BodyLimits(double limit = 150) {
  ChannelLimits l;
  const Armature& a = CanonicalArmature();
  for (const char* name : kBodyJoints) {
    const int j = a.FindJoint(name);
    for (int k = a.first_channel[j]; k < a.first_channel[j] + a.channel_counts[j]; ++k) {
      if (IsRotation(a.channel_types[k])) l.lower[k] = -limit, l.upper[k] = limit;
    }
  }
  return l;
}

int Channel(const char* joint, ChannelType type) {
  const Armature& a = CanonicalArmature();
  return a.FindChannel(a.FindJoint(joint), type);
}

// A bent, turned pose 3 m in front of the default camera.
PoseEstimate TruePose() {
  PoseEstimate e;
  e.result = FrameResult::kOk;
  e.channels = {};
  e.channels[0] = 150, e.channels[1] = -100, e.channels[2] = 3000;
  e.channels[Channel("hip", ChannelType::kYrotation)] = 160;  // facing the camera
  e.channels[Channel("rShldr", ChannelType::kZrotation)] = 40;
  e.channels[Channel("lForeArm", ChannelType::kYrotation)] = -50;
  e.channels[Channel("rThigh", ChannelType::kXrotation)] = -30;
  e.channels[Channel("lShin", ChannelType::kXrotation)] = 35;
  e.channels[Channel("chest", ChannelType::kXrotation)] = 10;
  return e;
}

// What the camera sees of a pose: every observable point, visible.
Keypoints2D Project(const PoseEstimate& pose, const Armature& body = CanonicalArmature()) {
  JointTransforms t;
  ForwardKinematics(body, pose.channels.data(), &t);
  const auto world = ObservablePoints(t);
  Keypoints2D k;
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    const Eigen::Vector3d c = WorldToCamera(world[p]);
    k.Set(p, static_cast<float>(c.x() / c.z()), static_cast<float>(c.y() / c.z()));
  }
  return k;
}

// The true pose with every body rotation off by a fixed pattern of up to 9
// degrees and the root 60 mm off: what a network might say.
PoseEstimate Perturbed(const PoseEstimate& truth) {
  PoseEstimate e = truth;
  const Armature& a = CanonicalArmature();
  int n = 0;
  for (const char* name : kBodyJoints) {
    const int j = a.FindJoint(name);
    for (int k = a.first_channel[j]; k < a.first_channel[j] + a.channel_counts[j]; ++k) {
      if (IsRotation(a.channel_types[k])) e.channels[k] += (n % 2 ? 1 : -1) * (3 + n % 7), ++n;
    }
  }
  e.channels[0] += 60;
  e.channels[2] -= 60;
  return e;
}

double RotationDistance(const PoseEstimate& a, const PoseEstimate& b) {
  double sum = 0;
  for (int k = 3; k < canonical::kChannelCount; ++k) sum += std::fabs(std::remainder(a.channels[k] - b.channels[k], 360.0));
  return sum;
}

std::shared_ptr<const Refiner> MakeRefiner(RefineOptions o = {}, const ChannelLimits& limits = BodyLimits()) {
  Result<std::shared_ptr<const Refiner>> r = Refiner::Create(o, limits);
  EXPECT_TRUE(r.ok()) << r.status().message();
  return *r;
}

const Camera kCamera = Camera::ForFrame(1920, 1080);

TEST(Refine, PullsAPerturbedPoseBackTowardItsKeypoints) {
  const PoseEstimate truth = TruePose();
  const Keypoints2D seen = Project(truth);
  PoseEstimate e = Perturbed(truth);
  const PoseEstimate before = e;
  const RefineStats s = MakeRefiner()->Refine(seen, kCamera, nullptr, &e);
  EXPECT_TRUE(s.refined);
  EXPECT_EQ(s.points, keypoints::kPointCount);
  EXPECT_GT(s.initial_pixels, 10.0);
  EXPECT_LT(s.final_pixels, 0.25 * s.initial_pixels);
  EXPECT_NEAR(s.final_pixels, ReprojectionPixels(e.channels.data(), seen, kCamera), 1e-9);
  EXPECT_LT(RotationDistance(e, truth), RotationDistance(before, truth));
}

TEST(Refine, LeavesAPoseThatAlreadyFitsWhereItIs) {
  const PoseEstimate truth = TruePose();
  PoseEstimate e = truth;
  MakeRefiner()->Refine(Project(truth), kCamera, nullptr, &e);
  for (int k = 0; k < canonical::kChannelCount; ++k) EXPECT_NEAR(e.channels[k], truth.channels[k], 1e-3) << k;
}

// The true pose's keypoints as a detector document gives them (BODY25 and
// OpenPose hands in pixels), with the right wrist `offset_pixels` to the
// right at `confidence`, read back through ToInternal as every input is.
Keypoints2D DetectedWithWristOutlier(float offset_pixels, float confidence) {
  DetectedPerson person = ToBody25(Project(TruePose()), kCamera);
  person.body[3 * keypoints::kRWrist] += offset_pixels;
  person.body[3 * keypoints::kRWrist + 2] = confidence;
  Result<Keypoints2D> points = ToInternal(person, kCamera);
  EXPECT_TRUE(points.ok()) << points.status().message();
  return *points;
}

TEST(Refine, IgnoresInvisiblePointsAndThoseBelowTheConfidenceThreshold) {
  const PoseEstimate truth = TruePose();
  Keypoints2D hidden = DetectedWithWristOutlier(166, 1.0f);
  hidden.Hide(keypoints::kRWrist);
  const Keypoints2D unsure = DetectedWithWristOutlier(166, 0.05f);  // below the default threshold 0.1
  ASSERT_FALSE(unsure.visible(keypoints::kRWrist));
  Keypoints2D nan_weight = DetectedWithWristOutlier(166, 1.0f);
  nan_weight.confidences[keypoints::kRWrist] = std::nanf("");  // a NaN weight counts as 0
  const auto refiner = MakeRefiner();
  PoseEstimate a = Perturbed(truth), b = a, c = a;
  const RefineStats sa = refiner->Refine(hidden, kCamera, nullptr, &a);
  const RefineStats sb = refiner->Refine(unsure, kCamera, nullptr, &b);
  refiner->Refine(nan_weight, kCamera, nullptr, &c);
  EXPECT_EQ(sa.points, sb.points);
  for (int k = 0; k < canonical::kChannelCount; ++k) {
    EXPECT_DOUBLE_EQ(a.channels[k], b.channels[k]) << k;
    EXPECT_DOUBLE_EQ(a.channels[k], c.channels[k]) << k;
  }
}

TEST(Refine, ALowConfidenceOutlierFromTheInputDocumentPullsLessThanAConfidentOne) {
  const PoseEstimate truth = TruePose();
  Keypoints2D sure = DetectedWithWristOutlier(50, 1.0f), unsure = DetectedWithWristOutlier(50, 0.2f);
  // Body only (as most detectors give): with the hand's own wrist point the
  // outlier fights 16 true hand points and hardly moves either way.
  for (int p = keypoints::kBodyPoints; p < keypoints::kPointCount; ++p) sure.Hide(p), unsure.Hide(p);
  EXPECT_FLOAT_EQ(sure.confidence(keypoints::kRWrist), 1.0f);
  EXPECT_FLOAT_EQ(unsure.confidence(keypoints::kRWrist), 0.2f);
  const auto refiner = MakeRefiner();
  PoseEstimate pulled_hard = truth, pulled_less = truth;
  refiner->Refine(sure, kCamera, nullptr, &pulled_hard);
  refiner->Refine(unsure, kCamera, nullptr, &pulled_less);
  // Distance of the fitted right wrist from the outlier: smaller when the outlier was trusted.
  Keypoints2D wrist_only;
  wrist_only.Set(keypoints::kRWrist, sure.u(keypoints::kRWrist), sure.v(keypoints::kRWrist));
  const double to_outlier_sure = ReprojectionPixels(pulled_hard.channels.data(), wrist_only, kCamera);
  const double to_outlier_unsure = ReprojectionPixels(pulled_less.channels.data(), wrist_only, kCamera);
  EXPECT_LT(to_outlier_sure, to_outlier_unsure - 5.0);
  EXPECT_LT(to_outlier_unsure, 50.0);  // and yet it still pulls a little
}

TEST(Refine, KeepsEveryRefinedChannelWithinItsLimits) {
  PoseEstimate truth = TruePose();
  const int shoulder = Channel("rShldr", ChannelType::kZrotation), forearm = Channel("lForeArm", ChannelType::kYrotation);
  ChannelLimits limits = BodyLimits();
  limits.lower[shoulder] = -5, limits.upper[shoulder] = 5;    // the truth (40) lies outside
  limits.lower[forearm] = -20, limits.upper[forearm] = -10;   // the truth (-50) lies outside
  PoseEstimate e = Perturbed(truth);
  e.channels[forearm] = -70;  // starts outside too: clamped
  const RefineStats s = MakeRefiner({}, limits)->Refine(Project(truth), kCamera, nullptr, &e);
  EXPECT_TRUE(s.refined);
  for (int k = 0; k < canonical::kChannelCount; ++k) {
    if (k < 6 || !IsRotation(CanonicalArmature().channel_types[k])) continue;
    EXPECT_GE(e.channels[k], limits.lower[k] - 1e-9) << CanonicalArmature().ChannelName(k);
    EXPECT_LE(e.channels[k], limits.upper[k] + 1e-9) << CanonicalArmature().ChannelName(k);
  }
  EXPECT_NEAR(e.channels[shoulder], 5, 0.5);  // pressed against the bound nearest the truth
}

TEST(Refine, LeavesChannelsWithoutRangeAtTheNetworksValue) {
  const PoseEstimate truth = TruePose();
  PoseEstimate e = Perturbed(truth);
  const int collar = Channel("rCollar", ChannelType::kZrotation);
  e.channels[collar] = 7;
  MakeRefiner()->Refine(Project(truth), kCamera, nullptr, &e);
  EXPECT_EQ(e.channels[collar], 7);
}

TEST(Refine, RefinesABatchExactlyAsFrameByFrame) {
  const PoseEstimate truth = TruePose();
  std::vector<Keypoints2D> seen;
  std::vector<PoseEstimate> batch;
  for (int i = 0; i < 3; ++i) {
    PoseEstimate t = truth;
    t.channels[0] += 200 * i;
    seen.push_back(Project(t));
    batch.push_back(Perturbed(t));
  }
  batch[1].result = FrameResult::kTooFewPoints;  // left alone
  const std::vector<PoseEstimate> network = batch;
  std::vector<PoseEstimate> single = batch;
  const auto refiner = MakeRefiner();
  refiner->RefineFrames(seen, kCamera, batch);
  for (int i = 0; i < 3; ++i) {
    refiner->Refine(seen[i], kCamera, nullptr, &single[i]);
    for (int k = 0; k < canonical::kChannelCount; ++k) EXPECT_EQ(batch[i].channels[k], single[i].channels[k]);
  }
  EXPECT_EQ(batch[1].channels, network[1].channels);
  EXPECT_NE(batch[0].channels, network[0].channels);
}

TEST(Refine, PullsASequenceFrameTowardThePreviousRefinedFrame) {
  const PoseEstimate truth = TruePose();
  const Keypoints2D seen = Project(truth);
  RefineOptions o;
  o.temporal = 20;
  const auto refiner = MakeRefiner(o);
  std::vector<Keypoints2D> frames = {seen, seen};
  std::vector<PoseEstimate> sequence = {truth, Perturbed(truth)};
  RefineSequenceState state;
  refiner->RefineSequence(frames, kCamera, sequence, &state);
  ASSERT_TRUE(state.previous.has_value());
  EXPECT_EQ(*state.previous, sequence[1].channels);
  PoseEstimate alone = Perturbed(truth), explicit_previous = Perturbed(truth);
  refiner->Refine(seen, kCamera, nullptr, &alone);
  refiner->Refine(seen, kCamera, sequence[0].channels.data(), &explicit_previous);
  EXPECT_EQ(explicit_previous.channels, sequence[1].channels);
  EXPECT_LT(RotationDistance(sequence[1], truth), RotationDistance(alone, truth));
}

TEST(Refine, AJointNoVisiblePointDependsOnSettlesBetweenTheNetworkAndThePreviousFrame) {
  const PoseEstimate truth = TruePose();
  Keypoints2D seen = Project(truth);
  for (int p : {keypoints::kNose, keypoints::kREye, keypoints::kLEye, keypoints::kREar, keypoints::kLEar}) seen.Hide(p);
  const int head = Channel("head", ChannelType::kYrotation);
  PoseEstimate network = Perturbed(truth), previous = truth;
  network.channels[head] = 10;
  previous.channels[head] = 40;
  RefineOptions o;
  o.temporal = 3;
  PoseEstimate alone = network, in_sequence = network;
  MakeRefiner(o)->Refine(seen, kCamera, nullptr, &alone);
  MakeRefiner(o)->Refine(seen, kCamera, previous.channels.data(), &in_sequence);
  EXPECT_EQ(alone.channels[head], 10) << "nothing pulls it away from the network";
  EXPECT_NEAR(in_sequence.channels[head], (10 + 3 * 40) / 4.0, 1e-9) << "(n + t q) / (1 + t)";
}

TEST(Refine, FallsBackToTheNetworksPoseWhenTheSolverCannotStart) {
  const PoseEstimate truth = TruePose();
  PoseEstimate behind = Perturbed(truth);
  behind.channels[2] = -3000;  // behind the camera: no projection exists
  const PoseEstimate before = behind;
  const RefineStats s = MakeRefiner()->Refine(Project(truth), kCamera, nullptr, &behind);
  EXPECT_FALSE(s.refined);
  EXPECT_EQ(behind.channels, before.channels);
  for (double v : behind.channels) EXPECT_TRUE(std::isfinite(v));
}

TEST(Refine, LeavesFramesWithoutAnEstimateOrVisiblePointsAlone) {
  PoseEstimate missing = Perturbed(TruePose());
  missing.result = FrameResult::kFilled;
  const PoseEstimate before = missing;
  EXPECT_FALSE(MakeRefiner()->Refine(Project(TruePose()), kCamera, nullptr, &missing).refined);
  EXPECT_EQ(missing.channels, before.channels);
  PoseEstimate unseen = Perturbed(TruePose());
  const RefineStats s = MakeRefiner()->Refine(Keypoints2D{}, kCamera, nullptr, &unseen);
  EXPECT_FALSE(s.refined);
  EXPECT_EQ(s.points, 0);
  EXPECT_EQ(unseen.channels, before.channels);
}

TEST(Refine, CauchyLossFitsToo) {
  RefineOptions o;
  o.loss = RefineLoss::kCauchy;
  PoseEstimate e = Perturbed(TruePose());
  const RefineStats s = MakeRefiner(o)->Refine(Project(TruePose()), kCamera, nullptr, &e);
  EXPECT_TRUE(s.refined);
  EXPECT_LT(s.final_pixels, 0.25 * s.initial_pixels);
}

TEST(RefineFingers, FingerRangesOpenOnlyTheFixedFingerChannels) {
  ChannelLimits training = BodyLimits();
  const int index_flex = Channel("rIndex1", ChannelType::kZrotation), left_flex = Channel("lIndex1", ChannelType::kZrotation);
  training.lower[index_flex] = training.upper[index_flex] = 5;  // fixed at 5 degrees
  training.lower[left_flex] = training.upper[left_flex] = -5;
  const int varying = Channel("rMid1", ChannelType::kZrotation);
  training.lower[varying] = -3, training.upper[varying] = 3;  // a training set that moves this finger
  const ChannelLimits open = WithFingerRanges(training);
  EXPECT_EQ(open.lower[index_flex], 5 - 20);
  EXPECT_EQ(open.upper[index_flex], 5 + 90) << "right hand: flexion is +Z";
  EXPECT_EQ(open.lower[left_flex], -5 - 90) << "left hand: mirrored";
  EXPECT_EQ(open.upper[left_flex], -5 + 20);
  EXPECT_EQ(open.lower[varying], -3);
  EXPECT_EQ(open.upper[varying], 3);
  EXPECT_FALSE(open.Refined(Channel("rIndex1", ChannelType::kXrotation))) << "no twist";
  EXPECT_FALSE(open.Refined(Channel("rIndex2", ChannelType::kYrotation))) << "the middle bone is a hinge";
  EXPECT_TRUE(open.Refined(Channel("rIndex1", ChannelType::kYrotation))) << "the base spreads";
  for (int k = 0; k < canonical::kChannelCount; ++k) {
    if (!IsFingerJoint(CanonicalArmature().channel_joints[k])) {
      EXPECT_EQ(open.lower[k], training.lower[k]);
      EXPECT_EQ(open.upper[k], training.upper[k]);
    }
  }
  EXPECT_TRUE(IsFingerJoint(CanonicalArmature().FindJoint("lPinky2")));
  EXPECT_FALSE(IsFingerJoint(CanonicalArmature().FindJoint("lHand")));
}

TEST(RefineFingers, BendsTheFingersTowardTheHandKeypoints) {
  PoseEstimate truth = TruePose();
  for (const char* finger : {"rIndex1", "rIndex2", "rMid1", "rMid2"}) truth.channels[Channel(finger, ChannelType::kZrotation)] = 50;
  const Keypoints2D seen = Project(truth);
  PoseEstimate fixed_fingers = TruePose(), bending = TruePose();  // the network: body right, fingers straight
  const RefineStats fixed = MakeRefiner({}, BodyLimits())->Refine(seen, kCamera, nullptr, &fixed_fingers);
  const RefineStats bent = MakeRefiner({}, WithFingerRanges(BodyLimits()))->Refine(seen, kCamera, nullptr, &bending);
  EXPECT_EQ(fixed_fingers.channels[Channel("rIndex1", ChannelType::kZrotation)], 0) << "fixed without finger ranges";
  EXPECT_GT(bending.channels[Channel("rIndex1", ChannelType::kZrotation)], 25);
  EXPECT_LT(bent.final_pixels, 0.5 * fixed.final_pixels);
}

TEST(RefineOptions, RejectsBadValuesNamingTheField) {
  RefineOptions o;
  const RefineOptions before = o;
  const std::pair<const char*, const char*> bad[] = {
      {"refine", "yes"},          {"refine.iterations", "0"},   {"refine.iterations", "2.5"},
      {"refine.iterations", "101"}, {"refine.loss", "l2"},      {"refine.loss_scale", "0"},
      {"refine.prior", "-1"},     {"refine.position_prior", "nan"}, {"refine.temporal", "1e9"},
      {"refine.prior", ""},       {"refine.prior", "1x"},
  };
  for (const auto& [field, value] : bad) {
    const Status s = SetRefineOption(field, value, &o);
    EXPECT_FALSE(s.ok()) << field << "=" << value;
    EXPECT_NE(s.message().find(field), std::string::npos) << s.message();
  }
  EXPECT_FALSE(SetRefineOption("refine.speed", "1", &o).ok());
  EXPECT_EQ(DescribeRefineOptions(o), DescribeRefineOptions(before));
  o.iterations = 0;
  EXPECT_FALSE(ValidateRefineOptions(o).ok());
  EXPECT_FALSE(Refiner::Create(o, BodyLimits()).ok());
}

TEST(RefineOptions, EveryFieldReadsBackWhatWasSet) {
  RefineOptions o;
  const std::pair<const char*, const char*> good[] = {
      {"refine", "on"},       {"refine.iterations", "7"}, {"refine.loss", "cauchy"}, {"refine.loss_scale", "4"},
      {"refine.prior", "0.5"}, {"refine.position_prior", "0"}, {"refine.temporal", "3"}};
  for (const auto& [field, value] : good) {
    ASSERT_TRUE(SetRefineOption(field, value, &o).ok()) << field;
    EXPECT_EQ(RefineOptionValue(o, field), value);
  }
  EXPECT_EQ(RefineOptionFields().size(), std::size(good));
  EXPECT_EQ(DescribeRefineOptions(o),
            "refine=on refine.iterations=7 refine.loss=cauchy refine.loss_scale=4 refine.prior=0.5 "
            "refine.position_prior=0 refine.temporal=3");
}

class ChannelLimitsFile : public ::testing::Test {
 protected:
  std::string Write(const std::string& text) {
    std::ofstream(path_) << text;
    return path_;
  }
  void TearDown() override { std::filesystem::remove(path_); }
  std::string path_ = (std::filesystem::temp_directory_path() /
                       ("refine_limits_" + std::to_string(::getpid()) + ".json"))
                          .string();
};

TEST_F(ChannelLimitsFile, ReadsBackWhatItWrote) {
  const ChannelLimits limits = BodyLimits(42.5);
  Result<ChannelLimits> read = ReadChannelLimits(Write(FormatChannelLimitsJson(limits, 5, "test")));
  ASSERT_TRUE(read.ok()) << read.status().message();
  EXPECT_EQ(read->lower, limits.lower);
  EXPECT_EQ(read->upper, limits.upper);
}

TEST_F(ChannelLimitsFile, RefusesMissingRepeatedAndInvertedChannels) {
  const std::string good = FormatChannelLimitsJson(BodyLimits(), 5, "test");
  EXPECT_FALSE(ReadChannelLimits(path_ + ".absent").ok());
  EXPECT_FALSE(ReadChannelLimits(Write("{")).ok());
  EXPECT_FALSE(ReadChannelLimits(Write("{\"format\": \"mocapnet-channel-limits\", \"version\": 2, \"channels\": []}")).ok());
  const Status missing = ReadChannelLimits(Write("{\"format\": \"mocapnet-channel-limits\", \"version\": 1, \"channels\": []}")).status();
  EXPECT_NE(missing.message().find("hip Zrotation"), std::string::npos) << missing.message();
  std::string inverted = good;
  const size_t at = inverted.find("\"lower\": -150.0");
  ASSERT_NE(at, std::string::npos);
  inverted.replace(at, 15, "\"lower\": 151.0");
  const Status s = ReadChannelLimits(Write(inverted)).status();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("channels["), std::string::npos) << s.message();
  std::string repeated = good;
  const size_t first = repeated.find("\"name\": \"hip Yrotation\"");
  ASSERT_NE(first, std::string::npos);
  repeated.replace(first, 23, "\"name\": \"hip Zrotation\"");
  EXPECT_NE(ReadChannelLimits(Write(repeated)).status().message().find("twice"), std::string::npos);
}

}  // namespace
}  // namespace mocapnet

namespace mocapnet {
namespace {

// Legs 10 % longer, arms 8 % shorter, a wider pelvis: a performer unlike the armature.
BodyProportions LongLegsShortArms() {
  Result<BodyProportions> p = ParseBodyProportions("thigh=1.1,shin=1.1,upper_arm=0.92,forearm=0.92,hip_width=1.08");
  EXPECT_TRUE(p.ok()) << p.status().message();
  return *p;
}

// Frame i of a varied sequence: the true pose turned, bent and moved differently.
PoseEstimate VariedPose(int i) {
  PoseEstimate e = TruePose();
  e.channels[Channel("hip", ChannelType::kYrotation)] = 160 - 25 * i;
  e.channels[Channel("rShldr", ChannelType::kZrotation)] = 40 - 9 * i;
  e.channels[Channel("lShldr", ChannelType::kXrotation)] = -20 + 7 * i;
  e.channels[Channel("rForeArm", ChannelType::kYrotation)] = 15 * (i % 3);
  e.channels[Channel("rThigh", ChannelType::kXrotation)] = -30 + 8 * i;
  e.channels[Channel("lThigh", ChannelType::kXrotation)] = 10 - 6 * i;
  e.channels[Channel("rShin", ChannelType::kXrotation)] = 5 * i;
  e.channels[0] = 150 - 40 * i;
  e.channels[2] = 3000 + 150 * i;
  return e;
}

// Mean distance (mm) of the canonical armature's joints under a's and b's
// channels with the root's position and rotation zeroed: the pose alone,
// as MPJPE-PA's alignment compares it.
double PoseDistance(const PoseEstimate& a, const PoseEstimate& b) {
  std::array<double, canonical::kChannelCount> ra = a.channels, rb = b.channels;
  for (int k = 0; k < 6; ++k) ra[k] = rb[k] = 0;
  JointTransforms ta, tb;
  ForwardKinematics(CanonicalArmature(), ra.data(), &ta);
  ForwardKinematics(CanonicalArmature(), rb.data(), &tb);
  double sum = 0;
  for (size_t j = 0; j < ta.positions.size(); ++j) sum += (ta.positions[j] - tb.positions[j]).norm();
  return sum / ta.positions.size();
}

TEST(RefineProportions, AFitThroughThePerformersLengthsBringsTheLimbAnglesCloserToTheTruth) {
  const BodyProportions body = LongLegsShortArms();
  const PoseEstimate truth = TruePose();
  const Keypoints2D seen = Project(truth, ScaledArmature(body));
  const auto canonical = MakeRefiner();
  Result<std::shared_ptr<const Refiner>> performer = canonical->WithProportions(body);
  ASSERT_TRUE(performer.ok()) << performer.status().message();
  EXPECT_EQ((*performer)->proportions().factors, body.factors);
  PoseEstimate a = Perturbed(truth), b = a;
  canonical->Refine(seen, kCamera, nullptr, &a);
  const RefineStats through_performer = (*performer)->Refine(seen, kCamera, nullptr, &b);
  EXPECT_TRUE(through_performer.refined);
  EXPECT_NEAR(through_performer.final_pixels, ReprojectionPixels(b.channels.data(), seen, kCamera), 1e-9)
      << "what the output shows, on the canonical armature";
  EXPECT_LT(PoseDistance(b, truth), PoseDistance(a, truth)) << "the angles come closer to the truth";
}

TEST(RefineProportions, TheOutputPassPlacesTheCanonicalArmatureOverThePerformersKeypoints) {
  BodyProportions big;
  big.factors.fill(1.15);  // a bigger performer: the first fit puts the root further off than the armature needs
  const PoseEstimate truth = TruePose();
  const Keypoints2D seen = Project(truth, ScaledArmature(big));
  const auto performer = *MakeRefiner()->WithProportions(big);
  PoseEstimate e = Perturbed(truth);
  const RefineStats s = performer->Refine(seen, kCamera, nullptr, &e);
  ASSERT_TRUE(s.refined);
  // The truth's own placement shows the smaller canonical armature off the keypoints.
  const double truth_on_canonical = ReprojectionPixels(truth.channels.data(), seen, kCamera);
  EXPECT_GT(truth_on_canonical, 15.0);
  EXPECT_LT(s.final_pixels, 0.5 * truth_on_canonical);
  EXPECT_LT(e.channels[2], truth.channels[2] - 200) << "the canonical armature comes nearer";
}

TEST(RefineProportions, EstimatesThePerformersSegmentsFromASequence) {
  const BodyProportions body = LongLegsShortArms();
  const Armature performer = ScaledArmature(body);
  std::vector<Keypoints2D> frames;
  std::vector<PoseEstimate> estimates;
  for (int i = 0; i < 8; ++i) {
    frames.push_back(Project(VariedPose(i), performer));
    estimates.push_back(Perturbed(VariedPose(i)));
  }
  const ProportionFit fit = MakeRefiner()->EstimateProportions(frames, kCamera, estimates);
  ASSERT_TRUE(fit.estimated);
  EXPECT_EQ(fit.frames, 8);
  EXPECT_LT(fit.final_pixels, 0.5 * fit.initial_pixels);
  // The overall size trades against the depth: compare the segments relative to the spine's.
  const double size = fit.proportions.factors[0];
  for (int s : {3, 4, 6, 7}) {  // upper_arm, forearm, thigh, shin
    EXPECT_NEAR(fit.proportions.factors[s] / size, body.factors[s], 0.04) << ProportionSegmentName(s);
  }
  EXPECT_GT(fit.proportions.factors[6] / size, fit.proportions.factors[3] / size + 0.1) << "legs longer than arms";
  // The same frames, the same answer.
  const ProportionFit again = MakeRefiner()->EstimateProportions(frames, kCamera, estimates);
  EXPECT_EQ(again.proportions.factors, fit.proportions.factors);
}

TEST(RefineProportions, WithoutAUsableFrameTheRefinersOwnProportionsAreKept) {
  std::vector<Keypoints2D> frames(3);
  std::vector<PoseEstimate> estimates(3);  // none estimated
  const ProportionFit fit = MakeRefiner()->EstimateProportions(frames, kCamera, estimates);
  EXPECT_FALSE(fit.estimated);
  EXPECT_EQ(fit.frames, 0);
  EXPECT_TRUE(fit.proportions.canonical());
}

TEST(RefineProportions, RefusesProportionsOutOfRange) {
  BodyProportions wild;
  wild.factors[6] = 2.0;
  Result<std::shared_ptr<const Refiner>> r = Refiner::Create({}, BodyLimits(), wild);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message(), "proportions.thigh must be in [0.5, 1.5], got 2");
}

}  // namespace
}  // namespace mocapnet
