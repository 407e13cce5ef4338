#include "json_fast_parse.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "json_fast_parse_testing.h"
#include "mocapnet/keypoint_json.h"

namespace mocapnet::json_fast_parse {
namespace {

using json = nlohmann::json;

using testing::EventRecorder;
using testing::SameNumberKinds;

// Documents as clients send them, and the corners of JSON's number and
// string forms.
const std::vector<std::string> kDocuments = {
    R"({"width":1920,"height":1080,"lambda":1.0,"frames":[{"people":[{"pose_keypoints_2d":[431.5,380.25,0.93,0,0,0]}]}]})",
    R"([1, -1, 0, -0.0, -0.5, -0e1, 18446744073709551615, -9223372036854775808, 9223372036854775807, 9223372036854775808])",
    R"([0.1, 1e5, 1E-5, -2.5e+3, 1e-320, 5e-324, 1.7976931348623157e308, 0.224841, 123456789012345678])",
    // a reply's small timings: exponents of the form e-0N are not the integer -0
    R"({"timing":{"parse_ms":0.164451,"refine_ms":3.1e-05,"total_ms":2E-07},"row":[-1.5e-09,1e-05]})",
    R"({"a": "caf\u00e9 \ud83d\ude00 \"quoted\" \\ \/ \b\f\n\r\t", "b": "", "c": "\u0000"})",
    R"({"k": 1, "k": 2, "z": [], "y": {}, "x": [[[]]], "w": [null, true, false]})",
    R"(  "a lone string"  )",
    "17",
    "null",
};

// Every document gives what nlohmann's own parser gives, number kinds
// included, and its callback sees the same events in the same order.
TEST(JsonFastParse, GivesWhatNlohmannGivesWithTheSameEvents) {
  for (const std::string& text : kDocuments) {
    std::vector<std::string> fast_events, nlohmann_events;
    const std::optional<json> fast = Parse(text, kMaxJsonDepth + 1, EventRecorder(&fast_events));
    ASSERT_TRUE(fast.has_value()) << text;
    const Keep record = EventRecorder(&nlohmann_events);
    const json expected = json::parse(text, json::parser_callback_t(record));
    EXPECT_EQ(fast->dump(), expected.dump()) << text;
    EXPECT_EQ(*fast, expected) << text;
    EXPECT_TRUE(SameNumberKinds(*fast, expected)) << text;
    EXPECT_EQ(fast_events, nlohmann_events) << text;
  }
}

// Whatever nlohmann would read otherwise, or refuse with its own message,
// the fast path leaves to it.
TEST(JsonFastParse, LeavesToNlohmannWhatItCouldReadOtherwise) {
  std::vector<std::string> refused = {
      "",                                    // empty
      "{\"a\": 1",                           // malformed
      "[1, 2,]",                             // malformed
      "[18446744073709551616]",              // an integer beyond 64 bits: nlohmann makes it a double
      "[1e400]",                             // beyond double's range
      "[\"\xff\"]",                          // not UTF-8
      "[1] [2]",                             // trailing content
      "[0, -0]",                             // -0: a signed integer in nlohmann
      "[1e-05, -0]",                         // the same after an exponent that looks like it
      std::string(66, '[') + std::string(66, ']'),  // deeper than the bound
  };
  std::string long_text = "[1";
  long_text.append(kFastParseMaxBytes, ' ');  // appended: GCC 12's -Wrestrict misfires on "[" + s + "]"
  long_text += ']';
  refused.push_back(long_text);  // longer than the fast path takes
  for (const std::string& text : refused) {
    EXPECT_FALSE(Parse(text, kMaxJsonDepth + 1, [](int, json::parse_event_t, json&) { return true; }).has_value())
        << text.substr(0, 40);
  }
}

// A refused event stops the fast path, which then gives nothing (ParseJson
// starts over with nlohmann, so its bounds give their usual errors).
TEST(JsonFastParse, StopsWhenAnEventIsRefused) {
  int seen = 0;
  EXPECT_FALSE(Parse("[1, 2, 3]", kMaxJsonDepth + 1, [&](int, json::parse_event_t, json&) { return ++seen < 3; }));
  EXPECT_EQ(seen, 3);
}

// Through ParseJson, bounds refuse a small document with the same errors as
// before the fast path existed.
TEST(JsonFastParse, ParseJsonBoundsStillRefuseSmallDocuments) {
  JsonLimit passed = JsonLimit::kNone;
  Result<json> counted = ParseJson(R"({"frames": [1, 2, 3]})", "request", {0, "frames", 2}, &passed);
  ASSERT_FALSE(counted.ok());
  EXPECT_EQ(counted.status().message(), "request: more than 2 elements in \"frames\"");
  EXPECT_EQ(passed, JsonLimit::kCounted);
  Result<json> deep = ParseJson(std::string(65, '[') + std::string(65, ']'), "request");
  ASSERT_FALSE(deep.ok());
  EXPECT_EQ(deep.status().message(), "request: JSON nested deeper than 64 levels");
  Result<json> ok = ParseJson(std::string(64, '[') + std::string(64, ']'), "request");
  EXPECT_TRUE(ok.ok()) << ok.status().message();
}

}  // namespace
}  // namespace mocapnet::json_fast_parse
