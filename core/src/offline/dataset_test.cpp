#include "mocapnet/offline/dataset.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "mocapnet/kinematics.h"

namespace mocapnet {
namespace {

namespace fs = std::filesystem;
using K = keypoints::Body;

// A small canonical library: the rest pose with a few arm and leg swings.
PoseLibrary SwingLibrary(int frames = 40) {
  const Armature& a = CanonicalArmature();
  PoseLibrary lib;
  lib.clip_names = {"swing"};
  lib.clip_first_pose = {0};
  lib.poses = MotionMatrix::Zero(frames, a.channel_count());
  for (int f = 0; f < frames; ++f) {
    const double phase = f * 0.3;
    lib.poses(f, a.first_channel[canonical::Joint("rShldr")] + 1) = 40 * std::sin(phase);
    lib.poses(f, a.first_channel[canonical::Joint("lShldr")]) = -60 + 20 * std::cos(phase);
    lib.poses(f, a.first_channel[canonical::Joint("rThigh")] + 1) = -30 * std::sin(phase);
    lib.poses(f, a.first_channel[canonical::Joint("lShin")] + 1) = 45 * (1 + std::sin(phase));
  }
  return lib;
}

double HeadingDistance(double a, double b) { return std::fabs(WrapDegrees(a - b)); }

struct Channels {
  const Armature& a = CanonicalArmature();
  int x = a.FindChannel(0, ChannelType::kXposition), y = a.FindChannel(0, ChannelType::kYposition),
      z = a.FindChannel(0, ChannelType::kZposition), rx = a.FindChannel(0, ChannelType::kXrotation),
      ry = a.FindChannel(0, ChannelType::kYrotation), rz = a.FindChannel(0, ChannelType::kZrotation);
};

TEST(Dataset, ProjectionIsThePinholeFormula) {
  const PoseLibrary lib = SwingLibrary();
  GeneratorOptions o;
  o.occlusion.enabled = false;
  SampleGenerator gen(&lib, o, ClassA(), 0);
  Channels ch;
  std::vector<double> row(canonical::kChannelCount, 0.0);
  row[ch.x] = 150;
  row[ch.y] = -100;
  row[ch.z] = 4000;
  row[ch.ry] = 180;
  Sample s;
  offline::Random rng = offline::Random::FromSeed(1);
  ASSERT_TRUE(gen.Render(row.data(), &s, &rng, false, false));
  JointTransforms pose;
  ForwardKinematics(CanonicalArmature(), row.data(), &pose);
  const auto world = ObservablePoints(pose);
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    const Eigen::Vector3d c = WorldToCamera(world[p]);
    const double x = o.camera.fx * c.x() / c.z() + o.camera.cx;
    const double y = o.camera.fy * c.y() / c.z() + o.camera.cy;
    EXPECT_NEAR(s.keypoints.u(p) * o.camera.fx + o.camera.cx, x, 1e-3);
    EXPECT_NEAR(s.keypoints.v(p) * o.camera.fy + o.camera.cy, y, 1e-3);
  }
  // World +Y is image up: the nose is above the hip in the image.
  EXPECT_LT(s.keypoints.v(K::kNose), s.keypoints.v(K::kMidHip));
  // ry = 180 faces the camera: the person's left side appears on image right.
  EXPECT_GT(s.keypoints.u(K::kLShoulder), s.keypoints.u(K::kRShoulder));
}

TEST(Dataset, ZeroRotationShowsTheBack) {
  const PoseLibrary lib = SwingLibrary();
  GeneratorOptions o;
  SampleGenerator gen(&lib, o, ClassA(), 0);
  Channels ch;
  std::vector<double> row(canonical::kChannelCount, 0.0);
  row[ch.z] = 3500;
  Sample s;
  offline::Random rng = offline::Random::FromSeed(1);
  ASSERT_TRUE(gen.Render(row.data(), &s, &rng, false, false));
  EXPECT_LT(s.keypoints.u(K::kLShoulder), s.keypoints.u(K::kRShoulder));
  // The face is behind the head: occlusion hides nose and eyes.
  EXPECT_FALSE(s.keypoints.visible(K::kNose));
  EXPECT_FALSE(s.keypoints.visible(K::kLEye));
}

TEST(Dataset, SamplesRespectTheirClassRanges) {
  const PoseLibrary lib = SwingLibrary();
  GeneratorOptions o;
  Channels ch;
  std::vector<OrientationClass> classes = HeadingSectors(2);
  classes.push_back(ClassA());
  ASSERT_EQ(classes[0].name, "B");
  ASSERT_EQ(classes[1].name, "C");
  for (size_t c = 0; c < classes.size(); ++c) {
    SampleGenerator gen(&lib, o, classes[c], c);
    int produced = 0;
    for (int i = 0; i < 150; ++i) {
      Sample s;
      if (!gen.Generate(0, i, &s)) continue;
      ++produced;
      EXPECT_LE(std::fabs(s.target[ch.rx]), 35.0);
      EXPECT_LE(std::fabs(s.target[ch.rz]), 35.0);
      EXPECT_LE(HeadingDistance(s.target[ch.ry], classes[c].ry_center), classes[c].ry_half_width + 1e-9);
      EXPECT_GE(s.target[ch.z], 1000.0);
      EXPECT_LE(s.target[ch.z], 5500.0);
      for (int p = 0; p < keypoints::kPointCount; ++p) {
        if (!s.keypoints.visible(p)) continue;
        // Visible points stay in the frame (noise of a few pixels aside).
        const double x = s.keypoints.u(p) * o.camera.fx + o.camera.cx;
        EXPECT_GT(x, -60.0);
        EXPECT_LT(x, o.camera.width + 60.0);
      }
    }
    EXPECT_GT(produced, 140) << classes[c].name;
  }
  EXPECT_EQ(SectorOf(0, 2), 0);
  EXPECT_EQ(SectorOf(179, 2), 1);
  EXPECT_EQ(SectorOf(-91, 2), 1);
  EXPECT_EQ(SectorOf(-89, 2), 0);
  EXPECT_EQ(SectorOf(100, 4), 1);
}

TEST(Dataset, PerturbationStaysWithinFiveDegrees) {
  const PoseLibrary lib = SwingLibrary();
  GeneratorOptions o;
  SampleGenerator gen(&lib, o, ClassA(), 0);
  const Armature& a = CanonicalArmature();
  const int shoulder = a.first_channel[canonical::Joint("rShldr")] + 1;
  const int chest = a.first_channel[canonical::Joint("chest")];
  bool moved = false;
  for (int i = 0; i < 50; ++i) {
    Sample s;
    if (!gen.Generate(3, i, &s)) continue;
    EXPECT_LE(std::fabs(s.target[shoulder] - lib.poses(s.pose, shoulder)), 5.0);
    EXPECT_EQ(s.target[chest], lib.poses(s.pose, chest));
    moved |= s.target[shoulder] != lib.poses(s.pose, shoulder);
  }
  EXPECT_TRUE(moved);
}

TEST(Dataset, PointsBehindTheTorsoOrANearerJointAreHidden) {
  std::array<Eigen::Vector3d, keypoints::kPointCount> cam;
  for (auto& p : cam) p = Eigen::Vector3d(900, 900, 3000);  // far to the side, out of the way
  cam[K::kRShoulder] = {-200, -500, 3000};
  cam[K::kLShoulder] = {200, -500, 3000};
  cam[K::kRHip] = {-150, 0, 3000};
  cam[K::kLHip] = {150, 0, 3000};
  cam[K::kREar] = {-70, -800, 3000};
  cam[K::kLEar] = {70, -800, 3000};
  cam[K::kLWrist] = {0, -250, 3300};   // behind the chest
  cam[K::kRWrist] = {0, -250, 2700};   // in front of it
  cam[K::kLAnkle] = {-200, -500, 3200};  // behind the right shoulder sphere
  const Camera camera = Camera::ForFrame(1920, 1080);
  Keypoints2D k;
  for (int p = 0; p < keypoints::kPointCount; ++p) k.Set(p, 0.1f, 0.1f);
  ApplySelfOcclusion(cam, camera, OcclusionOptions{}, &k);
  EXPECT_FALSE(k.visible(K::kLWrist));
  EXPECT_TRUE(k.visible(K::kRWrist));
  EXPECT_FALSE(k.visible(K::kLAnkle));
  EXPECT_TRUE(k.visible(K::kRShoulder));
  EXPECT_TRUE(k.visible(K::kNeck));
}

TEST(Dataset, OutOfFrameSamplesAreDropped) {
  const PoseLibrary lib = SwingLibrary();
  GeneratorOptions o;
  SampleGenerator gen(&lib, o, ClassA(), 0);
  Channels ch;
  std::vector<double> row(canonical::kChannelCount, 0.0);
  row[ch.z] = 1200;  // too close: the body spans more than the frame
  Sample s;
  offline::Random rng = offline::Random::FromSeed(1);
  EXPECT_FALSE(gen.Render(row.data(), &s, &rng, false, false));
  row[ch.z] = 4000;
  row[ch.x] = -2500;  // far to the side
  EXPECT_FALSE(gen.Render(row.data(), &s, &rng, false, false));
  row[ch.x] = 0;
  EXPECT_TRUE(gen.Render(row.data(), &s, &rng, false, false));
}

TEST(Dataset, SameSeedSameSamplesWhateverTheThreads) {
  const PoseLibrary lib = SwingLibrary();
  GeneratorOptions o;
  o.seed = 42;
  SampleGenerator gen(&lib, o, HeadingSectors(2)[1], 7);
  const int n = 90;
  std::vector<float> in1(n * nsdm::kInputSize), in2(n * nsdm::kInputSize);
  std::vector<double> t1(n * canonical::kChannelCount), t2(n * canonical::kChannelCount);
  const auto w1 = gen.GenerateBatch(2, 10, n, in1.data(), t1.data(), 1);
  const auto w2 = gen.GenerateBatch(2, 10, n, in2.data(), t2.data(), 3);
  ASSERT_EQ(w1, w2);
  EXPECT_GT(w1, n - 5);
  in1.resize(w1 * nsdm::kInputSize);
  in2.resize(w2 * nsdm::kInputSize);
  EXPECT_EQ(in1, in2);
  EXPECT_EQ(t1, t2);
  // Another epoch draws differently.
  std::vector<float> in3(n * nsdm::kInputSize);
  gen.GenerateBatch(3, 10, n, in3.data(), t2.data(), 2);
  in3.resize(in1.size());
  EXPECT_NE(in1, in3);
}

TEST(Dataset, AnEpochVisitsEveryPoseRepeatsTimes) {
  const PoseLibrary lib = SwingLibrary(25);
  GeneratorOptions o;
  SampleGenerator gen(&lib, o, ClassA(), 0);
  std::vector<int> visits(lib.pose_count(), 0);
  for (std::int64_t i = 0; i < gen.epoch_size(); ++i) {
    Sample s;
    gen.Generate(1, i, &s);
    ++visits[s.pose];
  }
  for (int v : visits) EXPECT_EQ(v, 3);
  // Indices past the epoch wrap into another full permutation.
  std::fill(visits.begin(), visits.end(), 0);
  for (std::int64_t i = gen.epoch_size(); i < 2 * gen.epoch_size(); ++i) {
    Sample s;
    gen.Generate(1, i, &s);
    ++visits[s.pose];
  }
  for (int v : visits) EXPECT_EQ(v, 3);
}

TEST(Dataset, TurningTheRootIsAWorldTurnWrittenUpright) {
  const Armature& a = CanonicalArmature();
  const int z = a.FindChannel(0, ChannelType::kZrotation), y = a.FindChannel(0, ChannelType::kYrotation),
            x = a.FindChannel(0, ChannelType::kXrotation);
  std::array<double, canonical::kChannelCount> row{};
  // A person facing backwards stored the way CMU files often do: Z and X near 180.
  for (const auto& [rz, ry, rx, heading] : std::vector<std::array<double, 4>>{
           {178.0, 20.0, -175.0, 30.0}, {0.0, 170.0, 0.0, 40.0}, {10.0, -60.0, 5.0, -150.0}}) {
    row[z] = rz, row[y] = ry, row[x] = rx;
    const Eigen::Matrix3d turned = AxisRotation(ChannelType::kYrotation, heading) * LocalRotation(a, 0, row.data());
    TurnRootAboutVertical(heading, row.data());
    EXPECT_LT((LocalRotation(a, 0, row.data()) - turned).norm(), 1e-9);
    EXPECT_LE(std::fabs(row[z]), 90.0);
    EXPECT_LE(std::fabs(row[x]), 90.0);
  }
  // Upright already: the heading adds to Y.
  row[z] = row[x] = 0.0;
  row[y] = 170.0;
  TurnRootAboutVertical(40.0, row.data());
  EXPECT_NEAR(row[y], -150.0, 1e-9);
}

TEST(Dataset, LoadsMotionFilesSkippingTheTPoseAndScalingToMillimetres) {
  const fs::path dir = fs::temp_directory_path() / "mocapnet_dataset_test";
  fs::create_directories(dir);
  Motion m;
  m.armature = CanonicalArmature();  // offsets in mm; the file's units are irrelevant here
  m.frames = MotionMatrix::Zero(9, canonical::kChannelCount);
  m.frame_time = 1.0 / 120;
  const int finger = m.armature.first_channel[canonical::Joint("rIndex2")];
  for (int f = 1; f < 9; ++f) {
    m.frames(f, 0) = 10.0 * f;  // Xposition in daz centimetres
    m.frames(f, 3) = 1.0;       // hip Zrotation: not a T-pose
    m.frames(f, finger) = 7.5;  // the daz files' constant finger curl
  }
  ASSERT_TRUE(WriteBvhFile((dir / "10_01.bvh").string(), m).ok());
  ASSERT_TRUE(WriteBvhFile((dir / "60_01.bvh").string(), m).ok());
  LibraryOptions lo;
  lo.stride = 4;
  Result<PoseLibrary> lib = LoadPoseLibrary({(dir / "10_01.bvh").string(), (dir / "60_01.bvh").string()}, lo);
  ASSERT_TRUE(lib.ok()) << lib.status().ToString();
  // 120 fps: frames 1, 5 of 1..8; 60 fps (stride 2): frames 1, 3, 5, 7.
  ASSERT_EQ(lib->pose_count(), 2 + 4);
  EXPECT_DOUBLE_EQ(lib->poses(0, 0), 100.0);
  EXPECT_DOUBLE_EQ(lib->poses(1, 0), 500.0);
  EXPECT_DOUBLE_EQ(lib->poses(3, 0), 300.0);
  EXPECT_EQ(lib->clip_first_pose[1], 2);
  // Both keep a pose every 1/30 s: the 60 fps file's header says 120.
  EXPECT_NEAR(lib->clip_pose_interval[0], 4.0 / 120, 1e-6);
  EXPECT_DOUBLE_EQ(lib->clip_pose_interval[1], 2.0 / 60);
  // A cgspeed Motionbuilder-friendly file (2752 frames, the first its added
  // T-pose) is retargeted on load; a skeleton of no known convention is
  // refused, naming the file.
  Result<PoseLibrary> mb = LoadPoseLibrary({"/usr/share/assimp/models/BVH/01_01.bvh"}, lo);
  ASSERT_TRUE(mb.ok()) << mb.status().ToString();
  EXPECT_EQ(mb->pose_count(), (2751 + 3) / 4);
  EXPECT_NE(mb->poses.row(0).segment(3, 3).norm(), 0.0);  // not the T-pose
  EXPECT_EQ(mb->poses.col(finger).cwiseAbs().maxCoeff(), 0.0);  // no daz clip: fingers at rest
  // With a daz clip beside it, the retargeted rows take the daz fingers.
  Result<PoseLibrary> mixed =
      LoadPoseLibrary({(dir / "10_01.bvh").string(), "/usr/share/assimp/models/BVH/01_01.bvh"}, lo);
  ASSERT_TRUE(mixed.ok()) << mixed.status().ToString();
  EXPECT_EQ(mixed->pose_count(), 2 + mb->pose_count());
  EXPECT_EQ(mixed->poses.col(finger).minCoeff(), 7.5);
  EXPECT_EQ(mixed->poses.col(finger).maxCoeff(), 7.5);
  const int shoulder = m.armature.first_channel[canonical::Joint("rShldr")];
  EXPECT_EQ(mixed->poses.block(2, shoulder, mb->pose_count(), 3), mb->poses.block(0, shoulder, mb->pose_count(), 3));
  Motion other_skeleton = m;
  other_skeleton.armature.names[1] = "belly";
  ASSERT_TRUE(WriteBvhFile((dir / "other.bvh").string(), other_skeleton).ok());
  Result<PoseLibrary> other = LoadPoseLibrary({(dir / "other.bvh").string()}, lo);
  ASSERT_FALSE(other.ok());
  EXPECT_NE(other.status().message().find("other.bvh"), std::string::npos);
  EXPECT_NE(other.status().message().find("no known skeleton convention"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Dataset, SplitListsAndSampleFilesRoundTrip) {
  const fs::path dir = fs::temp_directory_path() / "mocapnet_split_test";
  fs::create_directories(dir / "10");
  for (const char* f : {"10/10_01.bvh", "10/10_02.bvh", "10/10_03.bvh"}) std::ofstream(dir / f) << "x";
  std::ofstream(dir / "split.txt") << "# comment\ntrain 10/10_01.bvh\ntrain 10/10_02.bvh  # flipped\n"
                                      "exclude 10/10_02.bvh\nvalidation 10/10_03.bvh\n";
  Result<std::vector<std::string>> train = ReadSplitList((dir / "split.txt").string(), dir.string(), "train");
  ASSERT_TRUE(train.ok()) << train.status().ToString();
  ASSERT_EQ(train->size(), 1u);
  EXPECT_NE((*train)[0].find("10_01.bvh"), std::string::npos);

  const PoseLibrary lib = SwingLibrary();
  SampleGenerator gen(&lib, GeneratorOptions{}, ClassA(), 0);
  std::vector<Sample> samples(5);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(gen.Generate(0, i, &samples[i]));
  const std::string path = (dir / "samples.bin").string();
  ASSERT_TRUE(WriteSampleFile(path, samples).ok());
  Result<std::vector<Sample>> back = ReadSampleFile(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->size(), 5u);
  EXPECT_EQ((*back)[4].input, samples[4].input);
  EXPECT_EQ((*back)[4].target, samples[4].target);
  fs::resize_file(path, fs::file_size(path) - 3);
  EXPECT_FALSE(ReadSampleFile(path).ok());
  fs::remove_all(dir);
}

// Counts, over `count` samples of epoch 0, how often each thing the
// detector augmentation does was seen.
struct AugmentationCounts {
  int samples = 0, no_hands = 0, one_hand = 0, no_feet = 0, no_face = 0;
  double min_focal = 1e9, max_focal = 0;
};

bool AllHidden(const Keypoints2D& k, int first, int count) {
  for (int p = first; p < first + count; ++p) {
    if (k.visible(p)) return false;
  }
  return true;
}

AugmentationCounts CountAugmentation(const GeneratorOptions& o, int count) {
  const PoseLibrary lib = SwingLibrary();
  SampleGenerator gen(&lib, o, ClassA(), 0);
  AugmentationCounts c;
  Sample s;
  for (int i = 0; i < count; ++i) {
    if (!gen.Generate(0, i, &s)) continue;
    ++c.samples;
    const bool left = AllHidden(s.keypoints, keypoints::kLeftHandFirst, keypoints::kHandPoints);
    const bool right = AllHidden(s.keypoints, keypoints::kRightHandFirst, keypoints::kHandPoints);
    c.no_hands += left && right;
    c.one_hand += left != right;
    c.no_feet += AllHidden(s.keypoints, K::kLBigToe, 6);
    c.no_face += AllHidden(s.keypoints, K::kREye, 4);
  }
  return c;
}

TEST(DetectorAugmentation, RemovesHandsFeetAndFaceAtItsDocumentedRates) {
  GeneratorOptions o;
  o.drop_probability = 0;
  o.augmentation.enabled = true;
  const AugmentationCounts c = CountAugmentation(o, 4000);
  ASSERT_GT(c.samples, 3900);
  // Rates within a few standard errors of 4,000 draws (self-occlusion can
  // hide a whole hand or the face on its own, so those are lower bounds).
  EXPECT_NEAR(double(c.no_hands) / c.samples, 0.5, 0.06);
  EXPECT_GT(double(c.one_hand) / c.samples, 0.5 * 0.2 - 0.03);
  EXPECT_NEAR(double(c.no_feet) / c.samples, 0.3, 0.05);
  EXPECT_GT(double(c.no_face) / c.samples, 0.1 - 0.02);
  // Without it, hands are never all gone at once on this library.
  o.augmentation.enabled = false;
  EXPECT_LT(CountAugmentation(o, 1000).no_hands, 50);
}

TEST(DetectorAugmentation, ReportsSomeHiddenJointsAtAGuessedPosition) {
  const PoseLibrary lib = SwingLibrary();
  GeneratorOptions o;
  o.drop_probability = 0;
  o.max_noise_pixels = 0;
  o.augmentation.enabled = true;
  o.augmentation.both_hands_absent = o.augmentation.one_hand_absent = 0;
  o.augmentation.feet_absent = o.augmentation.face_absent = 0;
  auto visible = [&](double reported) {
    o.augmentation.hidden_reported = reported;
    SampleGenerator gen(&lib, o, ClassA(), 0);
    Sample s;
    int total = 0;
    for (int i = 0; i < 500; ++i) {
      if (gen.Generate(0, i, &s)) total += s.keypoints.VisibleCount();
    }
    return total;
  };
  const int none = visible(0), all = visible(1);
  EXPECT_GT(all, none + 500) << "a back view hides the face and more: reporting them all must show many more points";
  EXPECT_EQ(all, 500 * keypoints::kPointCount);
}

TEST(DetectorAugmentation, ScaledArmaturesChangeSegmentsLeftAndRightAlike) {
  BodyProportions f;
  f.factors[6] = 1.1;  // thigh
  const Armature a = ScaledArmature(f);
  const Armature& c = CanonicalArmature();
  for (const char* shin : {"rShin", "lShin"}) {
    const int j = c.FindJoint(shin);
    EXPECT_NEAR(a.offsets[j].norm(), 1.1 * c.offsets[j].norm(), 1e-9) << shin;
  }
  const int foot = c.FindJoint("rFoot");
  EXPECT_EQ(a.offsets[foot], c.offsets[foot]);
  EXPECT_EQ(a.names, c.names);
}

TEST(DetectorAugmentation, LensesVaryAndSamplesStayDeterministic) {
  const PoseLibrary lib = SwingLibrary();
  GeneratorOptions o;
  o.augmentation.enabled = true;
  o.augmentation.fov_min_degrees = o.augmentation.fov_max_degrees = 90;
  // With a 90 degree lens, a person can stand where a 60 degree one cannot
  // see: further off the axis (|u| up to tan 45 = 1 against tan 30 = 0.58).
  SampleGenerator wide(&lib, o, ClassA(), 0);
  Sample s;
  double widest = 0;
  for (int i = 0; i < 300; ++i) {
    if (wide.Generate(0, i, &s)) widest = std::max(widest, double(std::fabs(s.keypoints.u(K::kMidHip))));
  }
  EXPECT_GT(widest, 0.62);
  Sample again;
  ASSERT_TRUE(wide.Generate(0, 17, &s));
  ASSERT_TRUE(wide.Generate(0, 17, &again));
  EXPECT_EQ(s.input, again.input);
  EXPECT_EQ(s.target, again.target);
}

}  // namespace
}  // namespace mocapnet
