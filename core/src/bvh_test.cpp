#include "mocapnet/bvh.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

namespace mocapnet {
namespace {

const char* kAssimpClip = "/usr/share/assimp/models/BVH/01_01.bvh";

const char* kSmall =
    "HIERARCHY\n"
    "ROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "\tJOINT Chest\n\t{\n\t\tOFFSET 0 5.5 -1\n\t\tCHANNELS 3 Xrotation Yrotation Zrotation\n"
    "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 3 0\n\t\t}\n\t}\n"
    "\tJOINT Leg\n\t{\n\t\tOFFSET 1 -2 0\n\t\tCHANNELS 1 Xrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 -4 0\n\t\t}\n\t}\n"
    "}\n"
    "MOTION\nFrames: 2\nFrame Time: 0.0333333\n"
    "1 2 3 4 5 6 7 8 9 10\n"
    "-1 -2 -3 -4 -5 -6 -7 -8 -9 1e-3\n";

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

// Parses `text` and expects an error mentioning `line` and `what`.
void ExpectError(const std::string& text, int line, const std::string& what) {
  Result<Motion> m = ParseBvh(text, "test.bvh");
  ASSERT_FALSE(m.ok()) << "accepted: " << what;
  EXPECT_NE(m.status().message().find("test.bvh:" + std::to_string(line) + ":"), std::string::npos)
      << m.status().message();
  EXPECT_NE(m.status().message().find(what), std::string::npos) << m.status().message();
}

TEST(Bvh, ParsesASmallHierarchy) {
  Result<Motion> m = ParseBvh(kSmall, "small");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  const Armature& a = m->armature;
  ASSERT_EQ(a.joint_count(), 5);
  EXPECT_EQ(a.names[2], "Chest/End");
  EXPECT_TRUE(a.is_end_site[2]);
  EXPECT_EQ(a.parents[3], 0);
  EXPECT_EQ(a.channel_count(), 10);
  EXPECT_EQ(a.channel_types[4], ChannelType::kXrotation);
  EXPECT_EQ(a.first_channel[3], 9);
  EXPECT_DOUBLE_EQ(a.offsets[1].y(), 5.5);
  EXPECT_EQ(m->frame_count(), 2);
  EXPECT_DOUBLE_EQ(m->frame_time, 0.0333333);
  EXPECT_DOUBLE_EQ(m->frames(1, 9), 1e-3);
}

TEST(Bvh, AcceptsCrlfTabsExtraSpaceAndSplitColons) {
  std::string text = kSmall;
  std::string crlf;
  for (char c : text) {
    if (c == '\n') crlf += "  \r\n";
    else if (c == '\t') crlf += "\t \t";
    else crlf += c;
  }
  crlf = Replace(crlf, "Frames:", "Frames :");
  crlf = Replace(crlf, "Time:", "Time :");
  Result<Motion> m = ParseBvh(crlf, "crlf");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->frame_count(), 2);
  EXPECT_DOUBLE_EQ(m->frames(1, 0), -1.0);
}

TEST(Bvh, ReadsTheRealCmuClip) {
  Result<Motion> m = ReadBvhFile(kAssimpClip);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->armature.joint_count(), 31 + 7);  // joints + end sites
  EXPECT_EQ(m->armature.channel_count(), 96);
  EXPECT_EQ(m->frame_count(), 2752);
  EXPECT_NEAR(m->frame_time, 0.0083333, 1e-9);
  EXPECT_EQ(m->armature.names[0], "Hips");
  EXPECT_NEAR(m->frames(1, 0), 9.3722, 1e-9);
}

TEST(Bvh, RoundTripsToTheWrittenPrecision) {
  Result<Motion> m = ReadBvhFile(kAssimpClip);
  ASSERT_TRUE(m.ok());
  const std::string path = (std::filesystem::temp_directory_path() / ("mocapnet_bvh_roundtrip_" + std::to_string(::getpid()) + ".bvh")).string();
  ASSERT_TRUE(WriteBvhFile(path, *m).ok());
  Result<Motion> back = ReadBvhFile(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->armature.names, m->armature.names);
  ASSERT_EQ(back->armature.parents, m->armature.parents);
  ASSERT_EQ(back->armature.channel_types, m->armature.channel_types);
  for (int j = 0; j < m->armature.joint_count(); ++j) {
    EXPECT_LE((back->armature.offsets[j] - m->armature.offsets[j]).cwiseAbs().maxCoeff(), 0.5e-4);
  }
  ASSERT_EQ(back->frames.rows(), m->frames.rows());
  EXPECT_LE((back->frames - m->frames).cwiseAbs().maxCoeff(), 0.5e-4 + 1e-12);
  EXPECT_NEAR(back->frame_time, m->frame_time, 0.5e-8);
  // Writing the re-read motion again gives the same bytes.
  EXPECT_EQ(FormatBvh(*back), FormatBvh(*m));
}

TEST(Bvh, RejectsMalformedFilesWithLineAndReason) {
  const std::string ok = kSmall;
  ExpectError(ok.substr(0, ok.find("-1 -2")), 29, "truncated");
  ExpectError(Replace(ok, "1 2 3 4 5 6 7 8 9 10", "1 2 3 4 5 6 7 8 9"), 28, "has 9 values, expected 10");
  ExpectError(Replace(ok, "1 2 3 4 5 6 7 8 9 10", "1 2 3 4 5 6 7 8 9 10 11"), 28, "more than the expected 10");
  ExpectError(Replace(ok, "-5 -6", "-5 abc"), 29, "found 'abc'");
  ExpectError(Replace(ok, "-5 -6", "-5 nan"), 29, "finite number");
  ExpectError(Replace(ok, "-5 -6", "-5 inf"), 29, "finite number");
  ExpectError(Replace(ok, "OFFSET 0 5.5 -1", "OFFSET 0 five -1"), 8, "OFFSET value");
  ExpectError(Replace(ok, "Frames: 2", "Frames: 0"), 26, "zero frames");
  ExpectError(Replace(ok, "CHANNELS 1 Xrotation", "CHANNELS 1 Wrotation"), 18, "channel name");
  ExpectError(Replace(ok, "CHANNELS 1 Xrotation", "CHANNELS 2 Xrotation Xrotation"), 18, "repeats channel");
  ExpectError(Replace(ok, "\t\t}\n\t}\n}\nMOTION", "\t\t}\n\t}\nMOTION"), 24, "expected JOINT, End Site or '}'");
  ExpectError(ok.substr(0, ok.find("MOTION")), 25, "end of file");
  ExpectError(Replace(ok, "HIERARCHY", "HIERARCHIE"), 1, "expected 'HIERARCHY'");
  ExpectError(ok + "1 2 3 4 5 6 7 8 9 10\n", 30, "extra data");
  ExpectError(Replace(ok, "Frame Time: 0.0333333", "Frame Time: -1"), 27, "positive");
}

// Found with fuzz/bvh_fuzz.cpp (which crashes on it without the fix): a
// value whose %f form is longer than the writer's buffer (1e300 has 301
// digits before the point) was appended from past the end of it.
TEST(Bvh, HugeFiniteValuesRoundTrip) {
  Result<Motion> m = ParseBvh(Replace(kSmall, "-1 -2 -3", "-1e300 -2 -3"), "huge");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  const std::string written = FormatBvh(*m);
  Result<Motion> back = ParseBvh(written, "written");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->frames(1, 0), -1e300);
}

// Found with fuzz/bvh_fuzz.cpp (which aborts on it without the fix): a
// frame time the writer prints as 0.00000000 made a file that FormatBvh
// writes and ParseBvh refuses.
TEST(Bvh, FrameTimesBelowTheWritersPrecisionAreRefused) {
  ExpectError(Replace(kSmall, "Frame Time: 0.0333333", "Frame Time: 1e-9"), 27, "at least 0.00000001 s");
  Result<Motion> m = ParseBvh(Replace(kSmall, "Frame Time: 0.0333333", "Frame Time: 1e-8"), "short");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_TRUE(ParseBvh(FormatBvh(*m), "written").ok());
}

// Found with fuzz/bvh_fuzz.cpp (out of memory without the fix): a short
// file declaring 10^8 frames made the reader allocate frames x channels
// values before finding it truncated; with 100 joints of 6 channels that
// is 480 GB, more than any machine will lend (std::bad_alloc).
TEST(Bvh, AHugeFrameCountInAShortFileIsTruncationNotAnAllocation) {
  constexpr int kJoints = 100;
  std::string text = "HIERARCHY\n";
  for (int j = 0; j < kJoints; ++j) {
    text += (j == 0 ? "ROOT j0" : "JOINT j" + std::to_string(j)) +
            "\n{\nOFFSET 0 1 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n";
  }
  text += "End Site\n{\nOFFSET 0 1 0\n}\n";
  for (int j = 0; j < kJoints; ++j) text += "}\n";
  text += "MOTION\nFrames: 99999999\nFrame Time: 0.01\n";
  for (int c = 0; c < 6 * kJoints; ++c) text += c ? " 0" : "0";
  text += "\n";
  Result<Motion> m = ParseBvh(text, "test.bvh");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("declares 99999999 frames, the file has 1"), std::string::npos)
      << m.status().message();
}

TEST(Bvh, MissingFileIsNotFound) {
  Result<Motion> m = ReadBvhFile("/nonexistent/clip.bvh");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), Status::Code::kNotFound);
  EXPECT_NE(m.status().message().find("/nonexistent/clip.bvh"), std::string::npos);
}

}  // namespace
}  // namespace mocapnet
