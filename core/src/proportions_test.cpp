#include "mocapnet/proportions.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <unistd.h>

namespace mocapnet {
namespace {

std::string ParseError(std::string_view text) {
  Result<BodyProportions> p = ParseBodyProportions(text);
  EXPECT_FALSE(p.ok()) << text;
  return p.ok() ? "" : p.status().message();
}

TEST(Proportions, AListNamesSomeSegmentsAndTheOthersStayOne) {
  Result<BodyProportions> p = ParseBodyProportions("thigh=1.1,upper_arm=0.92");
  ASSERT_TRUE(p.ok()) << p.status().message();
  EXPECT_DOUBLE_EQ(p->factors[6], 1.1);
  EXPECT_DOUBLE_EQ(p->factors[3], 0.92);
  EXPECT_DOUBLE_EQ(p->factors[0], 1.0);
  EXPECT_FALSE(p->canonical());
  EXPECT_TRUE(BodyProportions{}.canonical());
}

TEST(Proportions, TheWrittenListReadsBack) {
  BodyProportions p;
  for (int s = 0; s < kProportionSegments; ++s) p.factors[s] = 0.9 + 0.025 * s;
  Result<BodyProportions> back = ParseBodyProportions(FormatBodyProportions(p));
  ASSERT_TRUE(back.ok()) << back.status().message();
  for (int s = 0; s < kProportionSegments; ++s) EXPECT_NEAR(back->factors[s], p.factors[s], 5e-4);
  EXPECT_EQ(FormatBodyProportions(BodyProportions{}),
            "spine=1.000,neck=1.000,shoulder_width=1.000,upper_arm=1.000,forearm=1.000,hip_width=1.000,"
            "thigh=1.000,shin=1.000");
}

TEST(Proportions, BadListsNameTheField) {
  EXPECT_EQ(ParseError("thig=1.1").substr(0, 35), "proportions: unknown segment 'thig'");
  EXPECT_EQ(ParseError("thigh=1.1x"), "proportions.thigh: '1.1x' is not a number");
  EXPECT_EQ(ParseError("thigh"), "proportions.thigh: '' is not a number");
  EXPECT_EQ(ParseError("thigh=2"), "proportions.thigh must be in [0.5, 1.5], got 2");
  EXPECT_EQ(ParseError("shin=nan"), "proportions.shin must be in [0.5, 1.5], got nan");
  EXPECT_EQ(ParseError("shin=1,shin=1.1"), "proportions.shin given twice");
  EXPECT_EQ(ParseError("").substr(0, 23), "proportions: empty list");
}

TEST(Proportions, ScaledArmaturesChangeOnlyTheirSegmentsLeftAndRightAlike) {
  BodyProportions p;
  p.factors[7] = 1.2;  // shin: the foot joints' offsets
  const Armature a = ScaledArmature(p);
  const Armature& c = CanonicalArmature();
  for (int j = 0; j < c.joint_count(); ++j) {
    const bool shin = c.names[j] == "rFoot" || c.names[j] == "lFoot";
    EXPECT_NEAR(a.offsets[j].norm(), (shin ? 1.2 : 1.0) * c.offsets[j].norm(), 1e-9) << c.names[j];
    EXPECT_EQ(ProportionSegmentOfJoint(j) == 7, shin) << c.names[j];
  }
}

class ProportionsFile : public ::testing::Test {
 protected:
  std::string Write(const std::string& text) {
    std::ofstream(path_) << text;
    return path_;
  }
  void TearDown() override { std::filesystem::remove(path_); }
  const std::string path_ =
      (std::filesystem::temp_directory_path() / ("proportions-" + std::to_string(::getpid()) + ".json")).string();
};

TEST_F(ProportionsFile, AJsonObjectOfSegmentsIsRead) {
  Result<BodyProportions> p = ReadBodyProportionsFile(Write(R"({"thigh": 1.1, "forearm": 0.9})"));
  ASSERT_TRUE(p.ok()) << p.status().message();
  EXPECT_DOUBLE_EQ(p->factors[6], 1.1);
  EXPECT_DOUBLE_EQ(p->factors[4], 0.9);
}

TEST_F(ProportionsFile, ErrorsNameTheFileAndTheKey) {
  Result<BodyProportions> p = ReadBodyProportionsFile(Write(R"({"thigh": "long"})"));
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().message(), path_ + ": proportions.thigh is not a number");
  p = ReadBodyProportionsFile(Write(R"({"tail": 1})"));
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().message().substr(0, path_.size() + 30), path_ + ": unknown segment 'tail' (expe");
  p = ReadBodyProportionsFile(Write(R"({"shin": 0.2})"));
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().message(), path_ + ": proportions.shin must be in [0.5, 1.5], got 0.2");
  p = ReadBodyProportionsFile(Write("[1, 2]"));
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.status().message().find("not a JSON object"), std::string::npos);
  EXPECT_FALSE(ReadBodyProportionsFile(path_ + ".missing").ok());
}

}  // namespace
}  // namespace mocapnet
