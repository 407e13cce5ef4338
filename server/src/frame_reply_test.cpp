#include "frame_reply.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <random>

#include "request.h"

namespace mocapnet::server {
namespace {

using nlohmann::json;

std::string Dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

// Class names of any kind: the model's are ASCII, but nothing here relies on it.
std::vector<std::string> Classes() {
  return {"front", "back \"quoted\" \\", "gauche \xc3\xa9\xe4\xb8\xad\xf0\x9f\x98\x80", "bad \xff\x80\n"};
}

// Channel values as the estimator may give them, the edges included: zero of
// both signs, values that round to -0, tiny and huge ones, non-finite ones.
double Channel(std::mt19937& rng) {
  static const std::vector<double> edges = {0.0, -0.0, -1e-9, 1e-9, 4e-5, -5e-5, 5e-324, 1e-300, 1e300, -1e300,
                                            std::numeric_limits<double>::quiet_NaN(),
                                            std::numeric_limits<double>::infinity(),
                                            -std::numeric_limits<double>::infinity()};
  if (std::uniform_int_distribution<int>(0, 9)(rng) == 0) {
    return edges[std::uniform_int_distribution<size_t>(0, edges.size() - 1)(rng)];
  }
  return std::uniform_real_distribution<double>(-5000, 5000)(rng);
}

PoseEstimate RandomEstimate(std::mt19937& rng, size_t classes) {
  PoseEstimate e;
  e.result = std::uniform_int_distribution<int>(0, 3)(rng) == 0 ? FrameResult::kTooFewPoints : FrameResult::kOk;
  e.class_index = std::uniform_int_distribution<int>(0, static_cast<int>(classes) - 1)(rng);
  const float headings[] = {-0.001f, 0.0f, 179.996f, std::numeric_limits<float>::quiet_NaN()};
  e.heading_degrees = std::uniform_int_distribution<int>(0, 4)(rng) == 0
                          ? headings[std::uniform_int_distribution<int>(0, 3)(rng)]
                          : std::uniform_real_distribution<float>(-180, 180)(rng);
  for (double& c : e.channels) c = Channel(rng);
  return e;
}

TEST(FrameReplyTest, GeneratedEstimateRepliesAreTheDomTheServiceBuiltByteForByteButTheirTotalTime) {
  std::mt19937 rng(64);
  const std::vector<std::string> classes = Classes();
  RefineOptions refine;
  refine.enabled = true;
  refine.loss_scale = 2.5;
  const std::string refine_texts[] = {Dump(RefineJson(RefineOptions{})), Dump(RefineJson(refine))};
  const std::string proportions[] = {"off", "auto", "spine=1.020,neck=0.950", "\xc3\xa9\"\\\x01\xff"};
  for (int reply = 0; reply < 400; ++reply) {
    const int frames = std::uniform_int_distribution<int>(1, 8)(rng);
    std::vector<PoseEstimate> estimates;
    std::vector<int> source;
    for (int f = 0; f < frames; ++f) {
      if (std::uniform_int_distribution<int>(0, 4)(rng) == 0) {
        source.push_back(-1);
        continue;
      }
      source.push_back(static_cast<int>(estimates.size()));
      estimates.push_back(RandomEstimate(rng, classes.size()));
    }
    const EstimateReplyParts parts{.classes = classes,
                                   .lambda = reply % 2 ? 1.0 : 2.0,
                                   .source = source,
                                   .estimates = estimates,
                                   .refine_json = refine_texts[reply % 2],
                                   .proportions = proportions[reply % 4],
                                   .parse_ms = std::round(std::uniform_real_distribution<double>(0, 5)(rng) * 1e4) / 1e4,
                                   .estimate_ms = reply % 7 == 0 ? 0.0 : 0.125 * reply,
                                   .refine_ms = reply % 3 == 0 ? 0.0 : 1e-5 * reply,
                                   .start = std::chrono::steady_clock::now()};
    const std::string text = EstimateReplyText(parts);
    const json read = json::parse(text);
    const double total_ms = read["timing"]["total_ms"].get<double>();
    EXPECT_GE(total_ms, 0.0);
    const json dom = EstimateReplyJson(parts, total_ms);
    ASSERT_EQ(read, json::parse(Dump(dom))) << "reply " << reply;
    // Byte for byte up to "total_ms", the one value not chosen here: an
    // arbitrary double, which Grisu2 (nlohmann) may write with more digits.
    const std::string dumped = Dump(dom);
    const std::string head = text.substr(0, text.find(",\"total_ms\":"));
    const std::string dumped_head = dumped.substr(0, dumped.find(",\"total_ms\":"));
    const size_t differ = std::mismatch(head.begin(), head.end(), dumped_head.begin(), dumped_head.end()).first - head.begin();
    ASSERT_EQ(head, dumped_head) << "reply " << reply << ", from byte " << differ << ": " << head.substr(differ, 40)
                                 << " against " << dumped_head.substr(differ, 40);
  }
}

TEST(FrameReplyTest, RowsAreRoundedToFourDecimalsWithoutNegativeZeroAndNonFiniteValuesAreNull) {
  const std::vector<std::string> classes = Classes();
  PoseEstimate e;
  e.result = FrameResult::kOk;
  e.class_index = 0;
  e.heading_degrees = -0.001f;
  e.channels.fill(0.0);
  e.channels[0] = 1.23456;
  e.channels[1] = -0.00004;
  e.channels[2] = std::numeric_limits<double>::quiet_NaN();
  e.channels[3] = -std::numeric_limits<double>::infinity();
  JsonText out;
  WriteFrame("ok", &e, classes, &e.channels, &out);
  const json frame = json::parse(out.text());
  EXPECT_EQ(frame["row"][0].get<double>(), 1.2346);
  int negative_zeros = 0;
  for (size_t at = out.text().find("-0.0"); at != std::string::npos; at = out.text().find("-0.0", at + 1)) ++negative_zeros;
  EXPECT_EQ(negative_zeros, 1) << "only the heading keeps -0: " << out.text();
  EXPECT_NE(out.text().find("\"heading\":-0.0,"), std::string::npos);
  EXPECT_TRUE(frame["row"][2].is_null());
  EXPECT_TRUE(frame["row"][3].is_null());
  EXPECT_EQ(frame["row"].size(), e.channels.size());
  EXPECT_EQ(out.text(), Dump(FrameJson("ok", &e, classes, &e.channels)));
}

TEST(FrameReplyTest, FramesWithoutAnEstimateHaveNeitherClassNorHeadingAndANullRow) {
  const std::vector<std::string> classes = Classes();
  PoseEstimate few;
  few.result = FrameResult::kTooFewPoints;
  for (const auto& [result, estimate] : {std::pair<const char*, const PoseEstimate*>{"no_person", nullptr},
                                         {"too_few_points", &few}}) {
    JsonText out;
    WriteFrame(result, estimate, classes, nullptr, &out);
    EXPECT_EQ(out.text(), std::string("{\"result\":\"") + result + "\",\"row\":null}");
  }
}

}  // namespace
}  // namespace mocapnet::server
