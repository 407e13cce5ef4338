#include "mocapnet/offline/asf_amc.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "mocapnet/kinematics.h"

namespace mocapnet {
namespace {

namespace fs = std::filesystem;

// A small skeleton: a spine up from the root, and a hip joint out to the
// side with a femur hanging from it, whose axis frame is turned 90 degrees
// about Y.
const char* kAsf =
    "# test skeleton\n"                      // 1
    ":version 1.10\n"                        // 2
    ":name test\n"                           // 3
    ":units\n"                               // 4
    "  mass 1.0\n"                           // 5
    "  length 0.45\n"                        // 6
    "  angle deg\n"                          // 7
    ":documentation\n"                       // 8
    "  free text, ignored\n"                 // 9
    ":root\n"                                // 10
    "   order TX TY TZ RX RY RZ\n"           // 11
    "   axis XYZ\n"                          // 12
    "   position 0 0 0\n"                    // 13
    "   orientation 0 0 0\n"                 // 14
    ":bonedata\n"                            // 15
    "  begin\n"                              // 16
    "     id 1\n"                            // 17
    "     name spine\n"                      // 18
    "     direction 0 1 0\n"                 // 19
    "     length 2\n"                        // 20
    "     axis 0 0 0 XYZ\n"                  // 21
    "    dof rx ry rz\n"                     // 22
    "    limits (-90.0 90.0)\n"              // 23
    "           (-90 90)\n"                  // 24
    "           (-inf inf)\n"                // 25
    "  end\n"                                // 26
    "  begin\n"                              // 27
    "     id 2\n"                            // 28
    "     name lfemur\n"                     // 29
    "     direction 0 -2 0\n"                // 30
    "     length 4\n"                        // 31
    "     axis 0 90 0 XYZ\n"                 // 32
    "    dof rx\n"                           // 33
    "    limits (-160.0 20.0)\n"             // 34
    "  end\n"                                // 35
    "  begin\n"                              // 36
    "     id 3\n"                            // 37
    "     name hipjoint\n"                   // 38
    "     direction 1 0 0\n"                 // 39
    "     length 1\n"                        // 40
    "     axis 0 0 0 XYZ\n"                  // 41
    "  end\n"                                // 42
    ":hierarchy\n"                           // 43
    "  begin\n"                              // 44
    "    root spine hipjoint\n"              // 45
    "    hipjoint lfemur\n"                  // 46
    "  end\n";                               // 47

const char* kAmc =
    "#!OML:ASF test.asf\n"        // 1
    ":FULLY-SPECIFIED\n"          // 2
    ":DEGREES\n"                  // 3
    "1\n"                         // 4
    "root 1 2 3 0 90 0\n"         // 5
    "spine 0 0 0\n"               // 6
    "lfemur 90\n"                 // 7
    "2\n"                         // 8
    "root 0 0 0 0 0 0\n"          // 9
    "lfemur 0\n"                  // 10
    "spine 0 0 90\n";             // 11

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? s : s.replace(at, from.size(), to);
}

void ExpectMessage(const Status& status, int line, const std::string& what, const std::string& source) {
  ASSERT_FALSE(status.ok()) << "accepted: " << what;
  EXPECT_NE(status.message().find(source + ":" + std::to_string(line) + ":"), std::string::npos) << status.message();
  EXPECT_NE(status.message().find(what), std::string::npos) << status.message();
}

void ExpectAsfError(const std::string& text, int line, const std::string& what) {
  Result<AsfSkeleton> s = ParseAsf(text, "t.asf");
  ExpectMessage(s.status(), line, what, "t.asf");
}

void ExpectAmcError(const std::string& text, int line, const std::string& what) {
  Result<AsfSkeleton> skeleton = ParseAsf(kAsf, "t.asf");
  ASSERT_TRUE(skeleton.ok()) << skeleton.status().ToString();
  Result<Motion> m = ParseAmc(text, "t.amc", *skeleton);
  ExpectMessage(m.status(), line, what, "t.amc");
}

TEST(AsfAmc, ParsesTheSkeleton) {
  Result<AsfSkeleton> s = ParseAsf(kAsf, "t.asf");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->name, "test");
  EXPECT_DOUBLE_EQ(s->length, 0.45);
  EXPECT_NEAR(MillimetresPerAsfUnit(*s), 56.444, 1e-3);
  ASSERT_EQ(s->bones.size(), 3u);
  const AsfBone& femur = s->bones[s->FindBone("lfemur")];
  EXPECT_EQ(femur.id, 2);
  EXPECT_TRUE(femur.direction.isApprox(Eigen::Vector3d(0, -1, 0)));  // normalized
  EXPECT_EQ(femur.parent, s->FindBone("hipjoint"));
  ASSERT_EQ(femur.limits.size(), 1u);
  EXPECT_DOUBLE_EQ(femur.limits[0].first, -160.0);
  const AsfBone& spine = s->bones[s->FindBone("spine")];
  ASSERT_EQ(spine.limits.size(), 3u);
  EXPECT_TRUE(std::isinf(spine.limits[2].second));
  EXPECT_EQ(s->root_children, (std::vector<int>{s->FindBone("spine"), s->FindBone("hipjoint")}));

  const Armature a = AsfArmature(*s);
  EXPECT_EQ(a.names, (std::vector<std::string>{"root", "spine", "spine/End", "hipjoint", "lfemur", "lfemur/End"}));
  EXPECT_EQ(a.channel_count(), 6 + 3 + 0 + 3);  // the hip joint has no dofs
  EXPECT_TRUE(a.offsets[a.FindJoint("lfemur")].isApprox(Eigen::Vector3d(1, 0, 0)));  // the hip joint's end
  EXPECT_TRUE(a.offsets[a.FindJoint("lfemur/End")].isApprox(Eigen::Vector3d(0, -4, 0)));
}

TEST(AsfAmc, MotionGivesTheBonePositionsOfItsRotations) {
  Result<AsfSkeleton> s = ParseAsf(kAsf, "t.asf");
  ASSERT_TRUE(s.ok());
  Result<Motion> m = ParseAmc(kAmc, "t.amc", *s);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  ASSERT_EQ(m->frame_count(), 2);
  EXPECT_DOUBLE_EQ(m->frame_time, kAmcFrameTime);
  const Armature& a = m->armature;
  JointTransforms pose;
  // Frame 1: the root at (1, 2, 3) turned 90 degrees about Y takes the hip
  // joint's end (1, 0, 0) to (0, 0, -1). The femur's rx = 90 is a turn about
  // its axis frame's X, which Ry(90) takes to -Z: the bone (0, -4, 0) turns to
  // (-4, 0, 0) locally and (0, 0, 4) in the world.
  ForwardKinematics(a, m->frames.row(0).data(), &pose);
  EXPECT_TRUE(pose.positions[a.FindJoint("lfemur")].isApprox(Eigen::Vector3d(1, 2, 2), 1e-9));
  EXPECT_TRUE(pose.positions[a.FindJoint("lfemur/End")].isApprox(Eigen::Vector3d(1, 2, 6), 1e-9))
      << pose.positions[a.FindJoint("lfemur/End")].transpose();
  // Frame 2: the spine turned 90 degrees about Z points along -X.
  ForwardKinematics(a, m->frames.row(1).data(), &pose);
  EXPECT_TRUE(pose.positions[a.FindJoint("spine/End")].isApprox(Eigen::Vector3d(-2, 0, 0), 1e-9));
  EXPECT_TRUE(pose.positions[a.FindJoint("lfemur/End")].isApprox(Eigen::Vector3d(1, -4, 0), 1e-9));
}

TEST(AsfAmc, RadiansAndPartialFrames) {
  // Angles in radians from the ASF; without :FULLY-SPECIFIED a bone left out
  // keeps its previous values.
  const std::string asf = Replace(Replace(kAsf, "angle deg", "angle rad"), "axis 0 90 0 XYZ", "axis 0 1.5707963267948966 0 XYZ");
  Result<AsfSkeleton> s = ParseAsf(asf, "t.asf");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_NEAR(s->bones[s->FindBone("lfemur")].axis.y(), 90.0, 1e-9);
  Result<Motion> m = ParseAmc("1\nroot 0 0 0 0 0 0\nspine 0 0 1.5707963267948966\nlfemur 0\n2\nroot 0 0 0 0 0 0\n",
                              "t.amc", *s);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  JointTransforms pose;
  ForwardKinematics(m->armature, m->frames.row(1).data(), &pose);
  EXPECT_TRUE(pose.positions[m->armature.FindJoint("spine/End")].isApprox(Eigen::Vector3d(-2, 0, 0), 1e-9));
  // ":DEGREES" in the AMC overrides the ASF's radians.
  Result<Motion> degrees = ParseAmc(":DEGREES\n1\nroot 0 0 0 0 0 0\nspine 0 0 90\nlfemur 0\n", "t.amc", *s);
  ASSERT_TRUE(degrees.ok()) << degrees.status().ToString();
  ForwardKinematics(degrees->armature, degrees->frames.row(0).data(), &pose);
  EXPECT_TRUE(pose.positions[degrees->armature.FindJoint("spine/End")].isApprox(Eigen::Vector3d(-2, 0, 0), 1e-9));
}

TEST(AsfAmc, MalformedSkeletonsNameTheLine) {
  const std::string asf = kAsf;
  ExpectAsfError(Replace(asf, "length 4", "length nan"), 31, "finite number");
  ExpectAsfError(Replace(asf, "length 4", "length inf"), 31, "finite number");
  ExpectAsfError(Replace(asf, "length 4", "length -4"), 31, "length >= 0");
  ExpectAsfError(Replace(asf, "direction 0 -2 0", "direction 0 -2"), 30, "3 number(s)");
  ExpectAsfError(Replace(asf, "    root spine hipjoint", "    root spine hipjoint knee"), 45, "unknown bone 'knee'");
  ExpectAsfError(Replace(asf, "    hipjoint lfemur", "    hipjoint lfemur\n    spine lfemur"), 47, "parent twice");
  ExpectAsfError(Replace(asf, "    hipjoint lfemur\n", ""), 27, "'lfemur' is not attached");
  ExpectAsfError(Replace(asf, "    hipjoint lfemur", "    lfemur lfemur"), 27, "'lfemur' is not attached");
  ExpectAsfError(Replace(asf, "dof rx\n", "dof rx tx\n"), 33, "unsupported dof 'tx'");
  ExpectAsfError(Replace(asf, "dof rx\n", "dof rx rw\n"), 33, "expected a dof");
  ExpectAsfError(Replace(asf, "dof rx\n", "dof rx rx\n"), 33, "given twice");
  ExpectAsfError(Replace(asf, "           (-inf inf)\n", ""), 23, "3 limit pair(s)");
  ExpectAsfError(Replace(asf, "(-160.0 20.0)", "(20.0 -160.0)"), 34, "lower bound");
  ExpectAsfError(Replace(asf, "axis 0 90 0 XYZ", "axis 0 90 0 XXZ"), 32, "rotation order");
  ExpectAsfError(Replace(asf, "angle deg", "angle grad"), 7, "'angle deg' or 'angle rad'");
  ExpectAsfError(Replace(asf, "     name hipjoint", "     name spine"), 36, "defined twice");
  ExpectAsfError(Replace(asf, "     id 3", "     colour 3"), 37, "expected id, name");
  ExpectAsfError(Replace(asf, ":documentation", ":docs"), 8, "expected a section");
  ExpectAsfError(asf.substr(0, asf.find("  end\n  begin\n     id 3")), 34, "expected 'end'");  // truncated in a bone
  ExpectAsfError(asf.substr(0, asf.find(":hierarchy")), 42, "':hierarchy' section");
  ExpectAsfError(asf.substr(0, asf.rfind("  end")), 46, "'end' of ':hierarchy'");
  ExpectAsfError(asf + ":hierarchy\n  begin\n  end\n", 48, "':hierarchy' given twice");
  ExpectAsfError(Replace(asf, ":bonedata", ":bonedata\n  begn"), 16, "expected 'begin'");
}

TEST(AsfAmc, MalformedMotionNamesTheLine) {
  const std::string amc = kAmc;
  ExpectAmcError(Replace(amc, "lfemur 90", "lfemur 90 0"), 7, "has 2 values, expected 1");
  ExpectAmcError(Replace(amc, "lfemur 90", "lfemur"), 7, "has 0 values, expected 1");
  ExpectAmcError(Replace(amc, "lfemur 90", "lfemur nan"), 7, "finite number");
  ExpectAmcError(Replace(amc, "lfemur 90", "lfemur -inf"), 7, "finite number");
  ExpectAmcError(Replace(amc, "lfemur 90", "lfemur 9O"), 7, "found '9O'");
  ExpectAmcError(Replace(amc, "lfemur 90", "rfemur 90"), 7, "unknown bone 'rfemur'");
  ExpectAmcError(Replace(amc, "lfemur 90", "spine 1 2 3"), 7, "'spine' given twice");
  ExpectAmcError(Replace(amc, "\n2\n", "\n3\n"), 8, "expected frame number 2");
  ExpectAmcError(Replace(amc, "lfemur 90\n", ""), 7, "frame 1 has no values for bone 'lfemur'");
  ExpectAmcError(amc.substr(0, amc.rfind("spine")), 10, "truncated");  // the last frame cut short
  ExpectAmcError(Replace(amc, ":DEGREES", ":DEGREE"), 3, "expected :FULLY-SPECIFIED");
  ExpectAmcError(":FULLY-SPECIFIED\n", 1, "zero frames");
  ExpectAmcError("root 0 0 0 0 0 0\n", 1, "expected a frame number");
}

// Every prefix of a valid file either parses or fails with a located
// message: truncation anywhere never crashes or hangs the readers.
TEST(AsfAmc, EveryTruncationIsAcceptedOrLocated) {
  const std::string asf = kAsf, amc = kAmc;
  for (size_t n = 0; n < asf.size(); ++n) {
    Result<AsfSkeleton> s = ParseAsf(asf.substr(0, n), "t.asf");
    if (!s.ok()) {
      EXPECT_EQ(s.status().message().rfind("t.asf:", 0), 0u) << n << ": " << s.status().message();
    }
  }
  Result<AsfSkeleton> skeleton = ParseAsf(asf, "t.asf");
  ASSERT_TRUE(skeleton.ok());
  int accepted = 0;
  for (size_t n = 0; n < amc.size(); ++n) {
    Result<Motion> m = ParseAmc(amc.substr(0, n), "t.amc", *skeleton);
    if (m.ok()) {
      ++accepted;
    } else {
      EXPECT_EQ(m.status().message().rfind("t.amc:", 0), 0u) << n << ": " << m.status().message();
    }
  }
  // AMC files declare no frame count, so a cut just after a frame's last
  // value ("lfemur 9", "lfemur 90", "lfemur 90\n") is a complete, shorter
  // file: at most 3 such cuts per frame, of the 2 frames.
  EXPECT_LE(accepted, 6);
}

TEST(AsfAmc, FindsTheSkeletonBesideTheMotion) {
  const fs::path dir = fs::temp_directory_path() / "mocapnet_asf_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "13_29.amc") << kAmc;
  EXPECT_FALSE(FindAsfFor((dir / "13_29.amc").string()).ok());
  std::ofstream(dir / "subject.asf") << kAsf;
  Result<std::string> only = FindAsfFor((dir / "13_29.amc").string());
  ASSERT_TRUE(only.ok());
  EXPECT_EQ(fs::path(*only).filename(), "subject.asf");
  std::ofstream(dir / "13.asf") << kAsf;
  Result<std::string> named = FindAsfFor((dir / "13_29.amc").string());
  ASSERT_TRUE(named.ok());
  EXPECT_EQ(fs::path(*named).filename(), "13.asf");
  Result<Motion> m = ReadAmcFile((dir / "13_29.amc").string(), *named);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->frame_count(), 2);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mocapnet
