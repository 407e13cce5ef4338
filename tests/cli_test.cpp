// End-to-end tests of the mocapnet command line on files the project makes:
// synth renders keypoints of known poses, convert turns them into BVH with
// the shipped models, and the project's own reader checks the result.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include <nlohmann/json.hpp>

#include "mocapnet/bvh.h"
#include "crowd_file.h"
#include "mocapnet/kinematics.h"
#include "mocapnet/tracking.h"
#include "run_command.h"

namespace mocapnet {
namespace {

namespace fs = std::filesystem;

using test_support::CommandResult;

CommandResult Mocapnet(const std::string& args) { return test_support::RunCommand(std::string(MOCAPNET_BIN) + " " + args); }

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mocapnet_cli_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string models() const { return std::string(MOCAPNET_SOURCE_DIR) + "/models"; }
  fs::path dir_;
};

double HeadingDistance(double a, double b) {
  return std::fabs(std::remainder(a - b, 360.0));
}

TEST_F(Cli, ConvertsOpenPoseFilesToACompleteBvh) {
  CommandResult synth = Mocapnet("synth --procedural 120 --count 12 --class C -o " + Path("kp"));
  ASSERT_EQ(synth.exit_code, 0) << synth.output;
  for (const char* lambda : {"1.0", "2.0"}) {
    const std::string out = Path(std::string("walk-") + lambda + ".bvh");
    CommandResult convert = Mocapnet("convert --from " + Path("kp") + " --size 1920 1080 --fps 25 --models " + models() +
                           " --lambda " + lambda + " --floor off -o " + out);
    ASSERT_EQ(convert.exit_code, 0) << convert.output;
    EXPECT_NE(convert.output.find("12 frames (+ T-pose), 12 estimated"), std::string::npos) << convert.output;
    Result<Motion> m = ReadBvhFile(out);
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    ASSERT_EQ(m->frame_count(), 13);
    EXPECT_EQ(m->armature.channel_count(), canonical::kChannelCount);
    EXPECT_NEAR(m->frame_time, 0.04, 1e-8);
    EXPECT_TRUE(m->frames.allFinite());
    for (int c = 3; c < canonical::kChannelCount; ++c) EXPECT_EQ(m->frames(0, c), 0.0) << "T-pose channel " << c;
    for (int f = 1; f < 13; ++f) {
      EXPECT_GT(m->frames(f, 2), 1000.0);  // in front of the camera
      EXPECT_LT(m->frames(f, 2), 7000.0);
    }
  }
}

TEST_F(Cli, FrontAndBackFacingPosesPickTheirClass) {
  for (const double heading : {0.0, 180.0}) {
    const std::string kp = Path("h" + std::to_string(static_cast<int>(heading)));
    ASSERT_EQ(Mocapnet("synth --procedural 60 --count 8 --heading " + std::to_string(heading) + " -o " + kp).exit_code, 0);
    const std::string out = kp + ".bvh";
    CommandResult convert = Mocapnet("convert --from " + kp + " --size 1920 1080 --models " + models() + " -o " + out);
    ASSERT_EQ(convert.exit_code, 0) << convert.output;
    Result<Motion> m = ReadBvhFile(out);
    ASSERT_TRUE(m.ok());
    const int ry = CanonicalArmature().FindChannel(0, ChannelType::kYrotation);
    for (int f = 1; f < m->frame_count(); ++f) {
      // The heading decides the class (back: within 90 deg of 0, front: of 180).
      EXPECT_LT(HeadingDistance(m->frames(f, ry), heading), 60.0) << "heading " << heading << " frame " << f;
    }
  }
}

TEST_F(Cli, BadInputFailsWithOneClearLineAndNoOutput) {
  fs::create_directories(dir_ / "bad");
  std::ofstream(dir_ / "bad" / "clip_000000000000_keypoints.json") << "{\"people\": [{\"pose_keypoints_2d\": [1, 2]}]}";
  const std::string out = Path("never.bvh");
  CommandResult r = Mocapnet("convert --from " + Path("bad") + " --size 1920 1080 --models " + models() + " -o " + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("clip_000000000000_keypoints.json"), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out + ".partial"));

  CommandResult size = Mocapnet("convert --from " + Path("bad") + " --size 0 1080 -o " + out);
  EXPECT_EQ(size.exit_code, 1);
  EXPECT_NE(size.output.find("--size"), std::string::npos) << size.output;
  CommandResult unknown = Mocapnet("convert --frm x");
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.output.find("--frm"), std::string::npos);
}

TEST_F(Cli, AFrameOfMorePeopleThanTheLimitIsRefusedNamingFileFrameAndCount) {
  const std::string crowd = test_support::WriteCrowdFile(dir_.string(), kMaxPeoplePerFrame + 1, 7);
  const std::string out = Path("crowd.bvh");
  const CommandResult r = Mocapnet("convert --from " + crowd + " --size 1920 1080 --models " + models() + " -o " + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find(crowd + " frame 7 has 17 people; at most 16 per frame"), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_FALSE(fs::exists(out));
  fs::remove(crowd);
  const std::string full = test_support::WriteCrowdFile(dir_.string(), kMaxPeoplePerFrame, 7);
  const CommandResult at_limit = Mocapnet("convert --quiet --from " + full + " --size 1920 1080 --refine off --models " +
                                          models() + " -o " + out);
  EXPECT_EQ(at_limit.exit_code, 0) << at_limit.output;
  EXPECT_TRUE(fs::exists(out)) << "16 people are converted";
}

TEST_F(Cli, EvalReportsTablesAndAnOracleScoresZero) {
  ASSERT_EQ(Mocapnet("synth --procedural 90 --count 30 -o " + Path("truth")).exit_code, 0);
  CommandResult eval = Mocapnet("eval --data " + Path("truth") + " --models " + models() +
                                " --lambda 2.0 --noise 0,10 --stride 2 --oracle");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  EXPECT_NE(eval.output.find("### ground_truth.bvh"), std::string::npos) << eval.output;
  EXPECT_NE(eval.output.find("| method | noise σ (px) | frames |"), std::string::npos);
  EXPECT_NE(eval.output.find("| oracle | 0 | 15 | 0 | 0.0 | 0.0 | - |"), std::string::npos) << eval.output;
  EXPECT_NE(eval.output.find("| oracle | 10 | 15 | 0 | 0.0 | 0.0 | - |"), std::string::npos) << eval.output;
  EXPECT_NE(eval.output.find("| mocapnet | 10 | 15 |"), std::string::npos) << eval.output;
  const std::string last = eval.output.substr(eval.output.rfind("Overall"));
  EXPECT_EQ(last.rfind("Overall MPJPE-PA at sigma = 0: ", 0), 0u) << last;
  EXPECT_EQ(std::count(last.begin(), last.end(), '\n'), 1);
  CommandResult json = Mocapnet("eval --data " + Path("truth") + " --models " + models() +
                                " --lambda 2.0 --stride 6 --format json --oracle");
  ASSERT_EQ(json.exit_code, 0) << json.output;
  EXPECT_NE(json.output.find("\"mpjpe_pa_mm\""), std::string::npos);
  EXPECT_NE(json.output.find("\"estimator_frames_per_second\""), std::string::npos);
}

// Mean |second difference| of the rotation channels (on the circle) of frames 1.. of a BVH motion.
double RotationJitter(const Motion& m) {
  double sum = 0;
  int n = 0;
  for (int f = 2; f + 1 < m.frame_count(); ++f) {
    for (int c = 3; c < canonical::kChannelCount; ++c) {
      const double a = std::remainder(m.frames(f + 1, c) - m.frames(f, c), 360.0);
      const double b = std::remainder(m.frames(f, c) - m.frames(f - 1, c), 360.0);
      sum += std::fabs(a - b);
      ++n;
    }
  }
  return sum / n;
}

TEST_F(Cli, ConvertSmoothsSequencesAndRecordsItsSettings) {
  ASSERT_EQ(Mocapnet("synth --procedural 120 --count 90 --sequence --noisy --heading 150 -o " + Path("kp")).exit_code, 0);
  // Frame 40 has nobody in it.
  std::ofstream(dir_ / "kp" / "sample_000000000040_keypoints.json", std::ios::trunc) << "{\"version\": 1.3, \"people\": []}";
  std::map<std::string, Motion> out;
  for (const char* filter : {"off", "causal", "offline"}) {
    const std::string bvh = Path(std::string(filter) + ".bvh");
    CommandResult r = Mocapnet("convert --from " + Path("kp") + " --size 1920 1080 --lambda 2.0 --models " + models() +
                               " --filter " + filter + " -o " + bvh);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("90 frames (+ T-pose), 89 estimated, 1 without a person"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(std::string("temporal: filter=") + filter + " filter.min_cutoff="), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("hysteresis.degrees="), std::string::npos) << r.output;
    Result<Motion> m = ReadBvhFile(bvh);
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    ASSERT_EQ(m->frame_count(), 91);
    EXPECT_TRUE(m->frames.allFinite());
    out[filter] = *m;
  }
  // Both filters reduce the frame-to-frame jitter of the per-frame output.
  const double off = RotationJitter(out["off"]);
  EXPECT_LT(RotationJitter(out["causal"]), 0.7 * off);
  EXPECT_LT(RotationJitter(out["offline"]), 0.7 * off);
  // The frame without a person (BVH row 41, after the T-pose): held live, interpolated offline.
  EXPECT_EQ(out["off"].frames.row(41), out["off"].frames.row(40));
  EXPECT_EQ(out["causal"].frames.row(41), out["causal"].frames.row(40));
  EXPECT_NE(out["offline"].frames.row(41), out["offline"].frames.row(40));
  EXPECT_NE(out["offline"].frames.row(41), out["offline"].frames.row(42));
  // Hysteresis and the One Euro parameters are options too.
  CommandResult tuned = Mocapnet("convert --from " + Path("kp") + " --size 1920 1080 --lambda 2.0 --models " + models() +
                                 " --filter causal --hysteresis 5 --hysteresis-frames 2 --min-cutoff 3 --beta 0 "
                                 "--position-min-cutoff 2 -o " + Path("tuned.bvh"));
  ASSERT_EQ(tuned.exit_code, 0) << tuned.output;
  EXPECT_NE(tuned.output.find("filter.min_cutoff=3 filter.beta=0 "), std::string::npos) << tuned.output;
  EXPECT_NE(tuned.output.find("hysteresis.degrees=5 hysteresis.frames=2"), std::string::npos) << tuned.output;

  for (const char* bad : {"--filter smooth", "--min-cutoff 0", "--beta -1", "--hysteresis-frames 0", "--hysteresis x"}) {
    CommandResult r = Mocapnet("convert --from " + Path("kp") + " --size 1920 1080 --models " + models() + " " + bad +
                               " -o " + Path("never.bvh"));
    EXPECT_EQ(r.exit_code, 1) << bad << ": " << r.output;
    const std::string option = std::string(bad).substr(0, std::string(bad).find(' '));
    EXPECT_EQ(r.output.rfind("mocapnet convert: " + option + ": ", 0), 0u) << r.output;
    EXPECT_FALSE(fs::exists(Path("never.bvh")));
  }
}

TEST_F(Cli, SequenceEvalScoresEveryTemporalSetting) {
  ASSERT_EQ(Mocapnet("synth --procedural 240 --count 240 --sequence -o " + Path("truth")).exit_code, 0);
  CommandResult md = Mocapnet("eval --sequence --data " + Path("truth") + " --models " + models() +
                              " --lambda 2.0 --noise 0,10 --stride 2");
  ASSERT_EQ(md.exit_code, 0) << md.output;
  EXPECT_NE(md.output.find("- ground_truth.bvh: 120 frames at"), std::string::npos) << md.output;
  EXPECT_NE(md.output.find("| setting | noise σ (px) | frames | not estimated | MPJPE-PA (mm) | jitter"), std::string::npos);
  for (const char* setting : {"| per frame | 10 |", "| hysteresis | 10 |", "| causal | 10 |", "| offline | 10 |"}) {
    EXPECT_NE(md.output.find(setting), std::string::npos) << setting << "\n" << md.output;
  }
  CommandResult js = Mocapnet("eval --sequence --data " + Path("truth") + " --models " + models() +
                              " --lambda 2.0 --noise 10 --stride 2 --format json --min-cutoff 0.8");
  ASSERT_EQ(js.exit_code, 0) << js.output;
  const nlohmann::json j = nlohmann::json::parse(js.output);
  EXPECT_NE(j["temporal"].get<std::string>().find("filter.min_cutoff=0.8"), std::string::npos);
  std::map<std::string, nlohmann::json> rows;
  for (const nlohmann::json& r : j["rows"]) rows[r["setting"].get<std::string>()] = r;
  ASSERT_EQ(rows.size(), 4u);
  const double raw = rows["per frame"]["jitter_mm_per_frame2"].get<double>();
  EXPECT_LT(rows["causal"]["jitter_mm_per_frame2"].get<double>(), raw);
  EXPECT_LT(rows["offline"]["jitter_mm_per_frame2"].get<double>(), raw);
  EXPECT_GT(rows["causal"]["lag_frames"].get<double>(), 0.0);  // a causal filter lags
  EXPECT_LT(std::fabs(rows["offline"]["lag_frames"].get<double>()), 0.5);
  EXPECT_GT(rows["per frame"]["truth_jitter_mm_per_frame2"].get<double>(), 0.0);
}

TEST_F(Cli, TrainingResumesFromItsCheckpoint) {
  const std::string train = "train --procedural 120 --lambda 6 --samples-per-epoch 1024 --validation-samples 256 "
                            "--batch 64 --minutes 5 --orientation-minutes 5 --out " + Path("model");
  CommandResult first = Mocapnet(train + " --epochs 1");
  ASSERT_EQ(first.exit_code, 0) << first.output;
  EXPECT_NE(first.output.find("B epoch 1:"), std::string::npos) << first.output;
  CommandResult second = Mocapnet(train + " --epochs 2");
  ASSERT_EQ(second.exit_code, 0) << second.output;
  EXPECT_NE(second.output.find("resumed at epoch 1"), std::string::npos) << second.output;
  EXPECT_NE(second.output.find("C epoch 2:"), std::string::npos) << second.output;
  EXPECT_EQ(second.output.find("C epoch 1:"), std::string::npos) << second.output;
  // Other motion must not continue these checkpoints (a grown split would
  // otherwise resume the old data's run without a word).
  const std::string other = "train --procedural 90" + train.substr(train.find(" --lambda"));
  CommandResult refused = Mocapnet(other + " --epochs 3");
  EXPECT_NE(refused.exit_code, 0) << refused.output;
  EXPECT_NE(refused.output.find("trained on other motion"), std::string::npos) << refused.output;
  // The result is a loadable model that converts keypoints.
  ASSERT_EQ(Mocapnet("synth --procedural 60 --count 4 -o " + Path("kp")).exit_code, 0);
  fs::create_directories(dir_ / "models");
  fs::rename(dir_ / "model", dir_ / "models" / "lambda-6.0");
  CommandResult convert = Mocapnet("convert --from " + Path("kp") + " --size 1920 1080 --models " + Path("models") +
                                   " --lambda 6 --refine off -o " + Path("out.bvh"));  // no channel limits in that folder
  EXPECT_EQ(convert.exit_code, 0) << convert.output;
}

// The "val mse" of `group`'s epoch `epoch` in a training log, or -1.
double ValidationLoss(const std::string& log, const std::string& group, int epoch) {
  const std::string key = group + " epoch " + std::to_string(epoch) + ":";
  const size_t line = log.find(key);
  if (line == std::string::npos) return -1;
  const size_t at = log.find("val mse ", line);
  return at == std::string::npos ? -1 : std::stod(log.substr(at + 8));
}

TEST_F(Cli, FineTuningStartsFromTheGivenModel) {
  const std::string common = "train --procedural 120 --samples-per-epoch 1024 --validation-samples 256 --batch 64 "
                             "--minutes 5 --orientation-minutes 5 --epochs 1";
  CommandResult donor = Mocapnet(common + " --lambda 6 --out " + Path("donor"));
  ASSERT_EQ(donor.exit_code, 0) << donor.output;
  std::ifstream manifest(dir_ / "donor" / "manifest.json");
  const nlohmann::json m = nlohmann::json::parse(manifest);
  const double kept = m["training"]["groups"]["B"]["validation_mse_kept_weights"].get<double>();
  // At a learning rate too small to move the weights, the first epoch of a
  // fine-tune scores what the donor's kept weights scored: it starts there.
  CommandResult tuned = Mocapnet(common + " --lambda 6 --lr 1e-8 --init-from " + Path("donor") + " --out " +
                                 Path("tuned"));
  ASSERT_EQ(tuned.exit_code, 0) << tuned.output;
  EXPECT_NEAR(ValidationLoss(tuned.output, "B", 1), kept, 0.0002 + 0.01 * kept) << tuned.output;
  CommandResult fresh = Mocapnet(common + " --lambda 6 --lr 1e-8 --out " + Path("fresh"));
  ASSERT_EQ(fresh.exit_code, 0) << fresh.output;
  EXPECT_GT(ValidationLoss(fresh.output, "B", 1), 1.5 * kept) << fresh.output;
  // Another lambda has other encoder sizes: refused, naming both.
  CommandResult other = Mocapnet(common + " --lambda 4 --init-from " + Path("donor") + " --out " + Path("other"));
  EXPECT_NE(other.exit_code, 0);
  EXPECT_NE(other.output.find("another lambda or other channels"), std::string::npos) << other.output;
  CommandResult bad = Mocapnet(common + " --lambda 6 --augmentation some --out " + Path("bad"));
  EXPECT_NE(bad.output.find("--augmentation must be detectors or none, got 'some'"), std::string::npos) << bad.output;
}

// Debian's assimp-testmodels clip: CMU 01_01, cgspeed Motionbuilder-friendly.
TEST_F(Cli, RetargetWritesCanonicalBvhAndComparesCopies) {
  const std::string clip = "/usr/share/assimp/models/BVH/01_01.bvh";
  const std::string out = Path("01_01_canonical.bvh");
  CommandResult r = Mocapnet("retarget --from " + clip + " -o " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("cgspeed-mb"), std::string::npos) << r.output;
  Result<Motion> m = ReadBvhFile(out);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->frame_count(), 2752);
  EXPECT_EQ(m->armature.channel_count(), 132);
  // The canonical output compared with the clip it came from agrees exactly.
  CommandResult same = Mocapnet("retarget --from " + clip + " --compare " + out);
  ASSERT_EQ(same.exit_code, 0) << same.output;
  EXPECT_NE(same.output.find("2751 frames, offset 0: MPJPE-PA mean 0.0 mm"), std::string::npos) << same.output;
  // A bad input: one line naming the file and its line, nothing written.
  std::ofstream(Path("bad.amc")) << "1\nroot 0 0 0 0 0 nan\n";
  std::ofstream(Path("bad.asf")) << ":bonedata\n:hierarchy\n  begin\n  end\n";
  const std::string never = Path("never.bvh");
  CommandResult bad = Mocapnet("retarget --from " + Path("bad.amc") + " -o " + never);
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.output.find("bad.amc:2:"), std::string::npos) << bad.output;
  EXPECT_EQ(std::count(bad.output.begin(), bad.output.end(), '\n'), 1) << bad.output;
  EXPECT_FALSE(fs::exists(never));
  EXPECT_FALSE(fs::exists(never + ".partial"));
  CommandResult asf = Mocapnet("retarget --from " + clip + " --asf " + Path("bad.asf") + " -o " + never);
  EXPECT_EQ(asf.exit_code, 1);
  EXPECT_NE(asf.output.find("--asf is for .amc files"), std::string::npos) << asf.output;
  CommandResult neither = Mocapnet("retarget --from " + clip);
  EXPECT_EQ(neither.exit_code, 1);
  EXPECT_NE(neither.output.find("-o"), std::string::npos) << neither.output;
}

TEST_F(Cli, ConvertWritesOneBvhPerPersonAndTheirTracks) {
  for (const char* ids : {"", " --ids"}) {
    const std::string kp = Path(*ids ? "scene-ids" : "scene"), out = Path(*ids ? "people-ids" : "people");
    CommandResult synth = Mocapnet("synth --procedural 120 --scene crossing --people 2 --count 40" + std::string(ids) +
                                   " -o " + kp);
    ASSERT_EQ(synth.exit_code, 0) << synth.output;
    CommandResult convert = Mocapnet("convert --from " + kp + " --size 1920 1080 --people all --lambda 2.0 --models " +
                                     models() + " -o " + out);
    ASSERT_EQ(convert.exit_code, 0) << convert.output;
    EXPECT_NE(convert.output.find("2 people"), std::string::npos) << convert.output;
    std::ifstream in(out + "/tracks.json");
    const nlohmann::json tracks = nlohmann::json::parse(in, nullptr, false);
    ASSERT_TRUE(tracks.is_object()) << "tracks.json is JSON";
    EXPECT_EQ(tracks["frames"], 40);
    ASSERT_EQ(tracks["people"].size(), 2u) << tracks.dump();
    std::vector<int> detector_ids;
    for (int k = 0; k < 2; ++k) {
      const nlohmann::json& person = tracks["people"][k];
      EXPECT_EQ(person["file"], "person-" + std::to_string(k) + ".bvh");
      Result<Motion> m = ReadBvhFile(out + "/" + person["file"].get<std::string>());
      ASSERT_TRUE(m.ok()) << m.status().ToString();
      const int span = person["last_frame"].get<int>() - person["first_frame"].get<int>() + 1;
      EXPECT_EQ(m->frame_count(), 1 + span) << "a T-pose, then one frame per frame of the track";
      EXPECT_TRUE(m->frames.allFinite());
      detector_ids.push_back(person["detector_id"].get<int>());
    }
    std::sort(detector_ids.begin(), detector_ids.end());
    EXPECT_EQ(detector_ids, (*ids ? std::vector<int>{100, 101} : std::vector<int>{-1, -1})) << "one track per performer";
    EXPECT_TRUE(tracks["main_person"].is_number());

    CommandResult main = Mocapnet("convert --from " + kp + " --size 1920 1080 --lambda 2.0 --models " + models() +
                                  " -o " + out + "/main.bvh");
    ASSERT_EQ(main.exit_code, 0) << main.output;
    Result<Motion> m = ReadBvhFile(out + "/main.bvh");
    ASSERT_TRUE(m.ok());
    EXPECT_EQ(m->frame_count(), 41) << "the default output keeps one frame per input frame";
  }
}

TEST_F(Cli, ABadPeopleValueFailsWithOneLine) {
  ASSERT_EQ(Mocapnet("synth --procedural 60 --count 3 -o " + Path("kp")).exit_code, 0);
  CommandResult r = Mocapnet("convert --from " + Path("kp") + " --size 1920 1080 --people some -o " + Path("x.bvh"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--people must be main or all, got 'some'"), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_FALSE(fs::exists(Path("x.bvh")));
  CommandResult eval = Mocapnet("track-eval --procedural 60 --people 2,9");
  EXPECT_EQ(eval.exit_code, 1);
  EXPECT_NE(eval.output.find("--people: '9'"), std::string::npos) << eval.output;
}

TEST_F(Cli, ABadWeightsValueIsRefusedNamingTheFlagAndValue) {
  ASSERT_EQ(Mocapnet("synth --procedural 60 --count 3 -o " + Path("kp")).exit_code, 0);
  CommandResult r = Mocapnet("convert --from " + Path("kp") + " --size 1920 1080 --weights fp16 --models " + models() +
                             " -o " + Path("x.bvh"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--weights: expected fp32, bf16 or int8, got 'fp16'"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(Path("x.bvh")));
  CommandResult bench = Mocapnet("bench --weights int4 --models " + models());
  EXPECT_EQ(bench.exit_code, 1);
  EXPECT_NE(bench.output.find("--weights: expected fp32, bf16 or int8, got 'int4'"), std::string::npos) << bench.output;
  for (const char* kind : {"fp32", "bf16", "int8"}) {
    CommandResult ok = Mocapnet("convert --from " + Path("kp") + " --size 1920 1080 --lambda 2.0 --weights " + kind +
                                " --models " + models() + " -o " + Path(std::string(kind) + ".bvh"));
    EXPECT_EQ(ok.exit_code, 0) << kind << ": " << ok.output;
  }
}

TEST_F(Cli, TrackEvalReportsSwitchesAccuracyAndSpeedPerScene) {
  CommandResult eval = Mocapnet("track-eval --procedural 120 --frames 60 --people 2 --lambda 2.0 --models " + models());
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  for (const char* row : {"| 2 apart, no ids |", "| 2 apart, ids |", "| 2 crossing, no ids |", "| 2 crossing, ids |"}) {
    EXPECT_NE(eval.output.find(row), std::string::npos) << row << "\n" << eval.output;
  }
  EXPECT_NE(eval.output.find("identity switches"), std::string::npos);
}

// Mean root depth (Zposition, mm) over the frames after the T-pose.
double MeanRootDepth(const Motion& m) {
  double sum = 0;
  for (int f = 1; f < m.frame_count(); ++f) sum += m.frames(f, 2);
  return sum / (m.frame_count() - 1);
}

TEST_F(Cli, ALensGivenWithFovPlacesTheRootAsTheDefaultDoes) {
  // The same walk, 4 m ahead, filmed with the default 60 degree lens and an 80 degree one.
  const std::string walk = "synth --procedural 90 --count 8 --sequence --heading 180 -o ";
  ASSERT_EQ(Mocapnet(walk + Path("k60")).exit_code, 0);
  ASSERT_EQ(Mocapnet(walk + Path("k80") + " --fov 80").exit_code, 0);
  int run = 0;
  auto depth = [&](const std::string& from, const std::string& lens) {
    const std::string out = Path(from + "-" + std::to_string(run++) + ".bvh");
    CommandResult r = Mocapnet("convert --from " + Path(from) + " --size 1920 1080 --models " + models() +
                               " --lambda 2.0 --filter off --floor off " + lens + " -o " + out);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    Result<Motion> m = ReadBvhFile(out);
    return m.ok() ? MeanRootDepth(*m) : 0.0;
  };
  const double reference = depth("k60", "");
  const double told = depth("k80", "--fov 80");
  const double focal = depth("k80", "--focal " + std::to_string(960.0 / std::tan(40.0 * M_PI / 180.0)));
  const double untold = depth("k80", "");
  ASSERT_GT(reference, 1000.0);
  EXPECT_NEAR(told / reference, 1.0, 0.05) << "80 deg render read with --fov 80: " << told << " vs " << reference;
  EXPECT_NEAR(focal / told, 1.0, 1e-3) << "--focal of the same lens";
  // Read as 60 degrees, the wider lens's smaller person looks farther away:
  // tan 40 / tan 30 = 1.45 times as far.
  EXPECT_GT(untold / reference, 1.3) << untold << " vs " << reference;
}

// The lower ankle's height (mm) in every frame after the T-pose.
std::vector<double> LowerAnkleHeights(const Motion& m) {
  const int left = m.armature.FindJoint("lFoot"), right = m.armature.FindJoint("rFoot");
  std::vector<double> heights;
  JointTransforms t;
  for (int f = 1; f < m.frame_count(); ++f) {
    ForwardKinematics(m.armature, m.frames.row(f).data(), &t);
    heights.push_back(std::min(t.positions[left].y(), t.positions[right].y()));
  }
  return heights;
}

double MedianOf(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

TEST_F(Cli, ConvertStandsAPitchedCamerasWalkOnItsFloor) {
  // A walk on the floor 4 m ahead of a camera 1.5 m up, looking down 15 degrees.
  CommandResult synth = Mocapnet("synth --procedural 90 --count 60 --sequence --heading 180 --camera-pitch 15 "
                                 "--camera-height 1500 -o " + Path("kp"));
  ASSERT_EQ(synth.exit_code, 0) << synth.output;
  std::map<std::string, Motion> out;
  for (const std::string floor : {"on", "off"}) {
    const std::string file = Path("walk-" + floor + ".bvh");
    CommandResult r = Mocapnet("convert --from " + Path("kp") + " --size 1920 1080 --models " + models() +
                               " --lambda 2.0 --floor " + floor + " -o " + file);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find(floor == "on" ? "floor: pitch " : "floor: off (camera frame)"), std::string::npos) << r.output;
    Result<Motion> m = ReadBvhFile(file);
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    ASSERT_EQ(m->frame_count(), 61);
    out[floor] = *m;
  }
  Result<Motion> truth = ReadBvhFile(Path("kp") + "/ground_truth-world.bvh");
  ASSERT_TRUE(truth.ok()) << truth.status().ToString();
  Motion truth_rows = *truth;  // LowerAnkleHeights skips a first (T-pose) row: give it one
  truth_rows.frames.conservativeResize(truth->frame_count() + 1, Eigen::NoChange);
  truth_rows.frames.bottomRows(truth->frame_count()) = truth->frames;
  const double truth_median = MedianOf(LowerAnkleHeights(truth_rows));
  // On: the feet on Y = 0, the first frame's root above the origin; off: the floor well below Y = 0.
  EXPECT_NEAR(MedianOf(LowerAnkleHeights(out["on"])), truth_median, 60.0);
  EXPECT_NEAR(out["on"].frames(1, 0), 0.0, 1e-3);
  EXPECT_NEAR(out["on"].frames(1, 2), 0.0, 1e-3);
  EXPECT_LT(MedianOf(LowerAnkleHeights(out["off"])), truth_median - 300.0);  // 1.5 m below a tilted camera
  for (int c = 3; c < canonical::kChannelCount; ++c) EXPECT_EQ(out["on"].frames(0, c), 0.0) << "T-pose channel " << c;
}

TEST_F(Cli, NewOptionsRefuseBadValuesWithOneLine) {
  ASSERT_EQ(Mocapnet("synth --procedural 90 --count 2 -o " + Path("kp")).exit_code, 0);
  const std::string convert = "convert --from " + Path("kp") + " --size 1920 1080 --models " + models() + " -o " +
                              Path("never.bvh") + " ";
  const struct {
    std::string args, error;
  } cases[] = {
      {convert + "--fov 0", "mocapnet convert: --fov: fov 0 is outside [1, 179] degrees"},
      {convert + "--fov 180", "mocapnet convert: --fov: fov 180 is outside [1, 179] degrees"},
      {convert + "--fov wide", "mocapnet convert: --fov: expected a number, got 'wide'"},
      {convert + "--focal -5", "mocapnet convert: --focal: fx -5 is outside [1, 1e+06] pixels"},
      {convert + "--focal 1000 --fov 70", "mocapnet convert: give either --fov or --focal, not both"},
      {convert + "--floor maybe", "mocapnet convert: --floor must be on or off, got 'maybe'"},
      {"synth --procedural 90 --count 2 --sequence -o " + Path("x") + " --camera-pitch 95",
       "mocapnet synth: --camera-pitch: 95 is outside [-89, 89]"},
      {"eval --data " + Path("kp") + " --models " + models() + " --floor on",
       "mocapnet eval: --floor and --camera-pitch/-roll/-height need --sequence"},
      {convert + "--coordinates metres",
       "mocapnet convert: --coordinates: expected auto, normalized or pixels, got 'metres'"},
      {"keypoints --from " + Path("kp") + " --size 1920 1080 --coordinates Pixels",
       "mocapnet keypoints: --coordinates: expected auto, normalized or pixels, got 'Pixels'"},
      {"synth --procedural 90 --count 2 -o " + Path("x") + " --fov -3",
       "mocapnet synth: --fov: fov -3 is outside [1, 179] degrees"},
      {"eval --data " + Path("kp") + " --models " + models() + " --layout coco19",
       "mocapnet eval: --layout: expected body25-hands or one of \"body25\", \"coco18\", \"coco17\", \"internal\", "
       "\"halpe26\", \"coco-wholebody\", \"mediapipe33\", got 'coco19'"},
      {"eval --data " + Path("kp") + " --models " + models() + " --fov 200",
       "mocapnet eval: --fov: fov 200 is outside [1, 179] degrees"},
      {convert + "--proportions thigh=2",
       "mocapnet convert: --proportions: proportions.thigh must be in [0.5, 1.5], got 2"},
      {convert + "--proportions shin=1,shin=1.1", "mocapnet convert: --proportions: proportions.shin given twice"},
      {convert + "--proportions " + Path("none.json"),
       "mocapnet convert: --proportions: '" + Path("none.json") +
           "' is not off, auto, a list such as thigh=1.1,shin=1.05, nor a readable file"},
      {convert + "--refine off --proportions auto",
       "mocapnet convert: --proportions auto changes only the refinement: it needs --refine on"},
      {"eval --data " + Path("kp") + " --models " + models() + " --proportions auto",
       "mocapnet eval: --proportions auto needs --refine on"},
      {"eval --data " + Path("kp") + " --models " + models() + " --refine on --proportions guess",
       "mocapnet eval: --proportions: expected off, auto, true or auto,true, got 'guess'"},
      {"eval --data " + Path("kp") + " --models " + models() + " --render-proportions random:2",
       "mocapnet eval: --render-proportions: random:S needs a spread S in (0, 0.5], got '2'"},
  };
  for (const auto& c : cases) {
    CommandResult r = Mocapnet(c.args);
    EXPECT_EQ(r.exit_code, 1) << c.args;
    EXPECT_EQ(r.output, c.error + "\n") << c.args;
  }
  EXPECT_FALSE(fs::exists(Path("never.bvh")));
}

TEST_F(Cli, ConvertFitsThroughThePerformersProportionsAndKeepsTheCanonicalArmature) {
  ASSERT_EQ(Mocapnet("synth --procedural 90 --count 30 --sequence --heading 150 -o " + Path("kp")).exit_code, 0);
  std::map<std::string, Motion> out;
  for (const std::string proportions : {"off", "auto", "thigh=1.1,upper_arm=0.92"}) {
    const std::string bvh = Path("p" + std::to_string(out.size()) + ".bvh");
    CommandResult r = Mocapnet("convert --from " + Path("kp") + " --size 1920 1080 --lambda 2.0 --models " + models() +
                               " --proportions " + proportions + " -o " + bvh);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    Result<Motion> m = ReadBvhFile(bvh);
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    EXPECT_TRUE(m->frames.allFinite());
    out[proportions] = *m;
    if (proportions == "auto") {
      EXPECT_NE(r.output.find("proportions=auto: person 0 spine="), std::string::npos) << r.output;
      EXPECT_NE(r.output.find(" frames, fit "), std::string::npos) << r.output;
    } else if (proportions == "off") {
      EXPECT_NE(r.output.find("; proportions=off\n"), std::string::npos) << r.output;
    } else {
      EXPECT_NE(r.output.find("proportions=spine=1.000,neck=1.000,shoulder_width=1.000,upper_arm=0.920,"), std::string::npos)
          << r.output;
    }
  }
  // The same armature every time (the proportions change only the fit), but other channels.
  EXPECT_EQ(out["auto"].armature.offsets, out["off"].armature.offsets);
  EXPECT_EQ(out["thigh=1.1,upper_arm=0.92"].armature.offsets, out["off"].armature.offsets);
  EXPECT_NE(out["thigh=1.1,upper_arm=0.92"].frames, out["off"].frames);
}

TEST_F(Cli, ConvertReportsHowFarItsMotionProjectsFromTheKeypoints) {
  ASSERT_EQ(Mocapnet("synth --procedural 90 --count 30 --sequence --heading 150 -o " + Path("kp")).exit_code, 0);
  // The "all" row of each report: raw and fitted percent of the torso.
  auto report = [&](const std::string& refine) {
    const std::string table = Path("reprojection-" + refine + ".txt");
    const CommandResult r = Mocapnet("convert --from " + Path("kp") + " --size 1920 1080 --lambda 2.0 --models " + models() +
                                     " --refine " + refine + " -o " + Path("r.bvh") + " --reprojection " + table);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("% after a 2D fit (30 frames)"), std::string::npos) << r.output;
    std::ifstream in(table);
    std::string line, group;
    std::vector<std::string> groups;
    double raw = -1, fitted = -1, all_raw = -1, all_fitted = -1;
    int frames = 0;
    std::getline(in, line), std::getline(in, line), std::getline(in, line);
    EXPECT_EQ(line, "# frames measured: 30 of 30");
    std::getline(in, line);  // the column names
    while (in >> group >> raw >> fitted >> frames) {
      groups.push_back(group);
      EXPECT_EQ(frames, 30) << group;
      if (group == "all") all_raw = raw, all_fitted = fitted;
    }
    EXPECT_EQ(groups, (std::vector<std::string>{"torso", "elbows", "hands", "knees", "feet", "all", "body", "fingers"}));
    // Then a line per visible point: its distances and mean offset.
    in.clear();
    int point_lines = 0;
    bool neck = false;
    while (std::getline(in, line)) {
      if (line.rfind("point ", 0) != 0 || line.rfind("point name", 0) == 0) continue;
      ++point_lines;
      neck = neck || line.rfind("point neck ", 0) == 0;
    }
    EXPECT_GT(point_lines, 10);
    EXPECT_TRUE(neck);
    return std::pair<double, double>(all_raw, all_fitted);
  };
  const auto [raw_off, fitted_off] = report("off");
  const auto [raw_on, fitted_on] = report("on");
  EXPECT_GT(raw_off, 0);
  EXPECT_LT(raw_on, raw_off);  // the refinement fits the keypoints
  EXPECT_LT(fitted_on, fitted_off);
  const CommandResult all = Mocapnet("convert --from " + Path("kp") + " --size 1920 1080 --models " + models() +
                                     " --people all -o " + Path("people") + " --reprojection " + Path("x.txt"));
  EXPECT_NE(all.exit_code, 0);
  EXPECT_NE(all.output.find("--reprojection measures the main person: it needs --people main"), std::string::npos) << all.output;
}

TEST_F(Cli, EvalRendersOnlyWhatALayoutGives) {
  ASSERT_EQ(Mocapnet("synth --procedural 90 --count 30 -o " + Path("truth")).exit_code, 0);
  auto overall = [&](const std::string& layout) {
    CommandResult r = Mocapnet("eval --data " + Path("truth") + " --models " + models() +
                               " --lambda 2.0 --stride 2 --no-baselines --layout " + layout);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    const size_t at = r.output.rfind("Overall MPJPE-PA");
    return at == std::string::npos ? std::string("none") : r.output.substr(at);
  };
  const std::string all = overall("body25-hands"), coco = overall("coco17"), internal = overall("internal");
  EXPECT_EQ(all, internal) << "BODY25 with hands gives every internal point";
  EXPECT_NE(coco, all) << "hiding toes, heels and hands changes the estimates";
}

TEST_F(Cli, EveryExampleInputIsRead) {
  const std::string examples = std::string(MOCAPNET_SOURCE_DIR) + "/proto/examples/";
  const struct {
    std::string file, size, shows;
  } cases[] = {
      {"openpose-body25-hands_000000000000_keypoints.json", "1920 1080", "(body25)"},
      {"alphapose-halpe26_000000000000_keypoints.json", "1920 1080", "(halpe26)"},
      {"rtmpose-wholebody.json", "1920 1080", "(coco-wholebody)"},
      {"mmpose-coco17.json", "1280 720", "(coco17)"},
      {"mocapnet1.csv", "1920 1080", "(body25)"},
      {"mocapnet2.csv", "1920 1080", "(internal)"},
  };
  for (const auto& c : cases) {
    CommandResult r = Mocapnet("keypoints --from " + examples + c.file + " --size " + c.size);
    ASSERT_EQ(r.exit_code, 0) << c.file << ": " << r.output;
    EXPECT_NE(r.output.find(c.shows), std::string::npos) << c.file << ": " << r.output;
    EXPECT_EQ(r.output.find("without a person; coordinates"), r.output.rfind("without a person; coordinates"));
  }
  CommandResult csv = Mocapnet("keypoints --from " + examples + "mocapnet2.csv --size 1920 1080");
  EXPECT_NE(csv.output.find("coordinates normalized"), std::string::npos) << csv.output;
  const std::string out = Path("v2.bvh");
  CommandResult convert = Mocapnet("convert --from " + examples + "mocapnet2.csv --size 1920 1080 --models " +
                                   models() + " --lambda 2.0 -o " + out);
  ASSERT_EQ(convert.exit_code, 0) << convert.output;
  EXPECT_NE(convert.output.find("coordinates normalized (auto), camera 60 deg fov"), std::string::npos)
      << convert.output;
}

TEST_F(Cli, EveryCommandDocumentsItsOptions) {
  for (const char* command :
       {"convert", "train", "eval", "track-eval", "bench", "synth", "keypoints", "inspect", "retarget", "limits"}) {
    CommandResult help = Mocapnet(std::string(command) + " --help");
    EXPECT_EQ(help.exit_code, 0) << command;
    EXPECT_NE(help.output.find("usage: mocapnet " + std::string(command)), std::string::npos) << help.output;
  }
  CommandResult convert = Mocapnet("convert --help");
  for (const char* option : {"--from", "--size", "--fps", "--lambda", "--models", "-o", "--threshold", "--filter",
                             "--hysteresis", "--hysteresis-frames", "--min-cutoff", "--beta", "--d-cutoff",
                             "--position-min-cutoff", "--position-beta", "--position-d-cutoff", "--people",
                             "--coordinates", "--fov", "--focal", "--refine", "--refine-iterations"}) {
    EXPECT_NE(convert.output.find(option), std::string::npos) << option;
  }
}

}  // namespace
}  // namespace mocapnet
