#include "json_text.h"

#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>

namespace mocapnet::server {
namespace {

using nlohmann::json;

std::string Dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

std::string NumberText(double v) {
  std::string out;
  AppendJsonNumber(v, &out);
  return out;
}

// A DOM written through the writer, member by member in the DOM's (sorted) order.
void Write(const json& v, JsonText* out) {
  switch (v.type()) {
    case json::value_t::object:
      out->BeginObject();
      for (const auto& [key, member] : v.items()) {
        out->Key(key);
        Write(member, out);
      }
      out->EndObject();
      break;
    case json::value_t::array:
      out->BeginArray();
      for (const json& element : v) Write(element, out);
      out->EndArray();
      break;
    case json::value_t::string: out->String(v.get_ref<const std::string&>()); break;
    case json::value_t::boolean: out->Bool(v.get<bool>()); break;
    case json::value_t::number_float: out->Number(v.get<double>()); break;
    case json::value_t::number_integer:
    case json::value_t::number_unsigned: out->Integer(v.get<int64_t>()); break;
    default: out->Null(); break;
  }
}

std::string Text(const json& v) {
  JsonText out;
  Write(v, &out);
  return out.Take();
}

// Strings of every kind a reply may carry: plain ASCII, quotes and
// backslashes, control characters, DEL, UTF-8 of 2 to 4 bytes, and invalid
// UTF-8 (a lone continuation byte, a truncated sequence, 0xFF).
std::string RandomString(std::mt19937& rng) {
  static const std::vector<std::string> pieces = {
      "a", "Z", "0", " ", "lambda", "\"", "\\", "/", "\n", "\t", "\r", "\b", "\f", std::string(1, '\0'), "\x01",
      "\x1f", "\x7f", "\xc3\xa9", "\xe4\xb8\xad", "\xf0\x9f\x98\x80", "\x80", "\xe4\xb8", "\xff", "\xed\xa0\x80"};
  std::string s;
  const int n = std::uniform_int_distribution<int>(0, 12)(rng);
  for (int i = 0; i < n; ++i) s += pieces[std::uniform_int_distribution<size_t>(0, pieces.size() - 1)(rng)];
  return s;
}

// Doubles as replies hold them (row values of 4 decimals, headings of 2,
// times in ms) and the edges: zeros of both signs, tiny and huge values,
// the bounds of nlohmann's decimal layout, and non-finite values.
double RealisticDouble(std::mt19937& rng) {
  static const std::vector<double> edges = {
      0.0, -0.0, 1.0, -1.0, 100000.0, 1e15, 1e16, 999999999999999.0, 1e-4, 9.9999e-5, 1e-5, 0.1, 1e21, 1e-300,
      5e-324, DBL_MIN, DBL_MAX, -DBL_MAX, 123456789012.5, std::numeric_limits<double>::quiet_NaN(),
      std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  switch (std::uniform_int_distribution<int>(0, 3)(rng)) {
    case 0: return edges[std::uniform_int_distribution<size_t>(0, edges.size() - 1)(rng)];
    case 1: return std::round(std::uniform_real_distribution<double>(-5000, 5000)(rng) * 1e4) / 1e4;
    case 2: return std::round(std::uniform_real_distribution<double>(-180, 180)(rng) * 100) / 100;
    default: return std::round(std::uniform_real_distribution<double>(0, 50)(rng) * 1e3) / 1e3;
  }
}

json RandomValue(std::mt19937& rng, int depth) {
  const int kind = std::uniform_int_distribution<int>(0, depth > 3 ? 5 : 7)(rng);
  switch (kind) {
    case 0: return nullptr;
    case 1: return std::uniform_int_distribution<int>(0, 1)(rng) == 1;
    case 2: return std::uniform_int_distribution<int64_t>(-1'000'000'000'000, 1'000'000'000'000)(rng);
    case 3: case 4: return RealisticDouble(rng);
    case 5: return RandomString(rng);
    case 6: {
      json a = json::array();
      for (int i = std::uniform_int_distribution<int>(0, 5)(rng); i > 0; --i) a.push_back(RandomValue(rng, depth + 1));
      return a;
    }
    default: {
      json o = json::object();
      for (int i = std::uniform_int_distribution<int>(0, 5)(rng); i > 0; --i) o[RandomString(rng)] = RandomValue(rng, depth + 1);
      return o;
    }
  }
}

TEST(JsonTextTest, GeneratedDocumentsAreTheirDomDumpByteForByte) {
  std::mt19937 rng(20);
  for (int i = 0; i < 3000; ++i) {
    const json document = RandomValue(rng, 0);
    ASSERT_EQ(Text(document), Dump(document)) << "document " << i;
  }
}

TEST(JsonTextTest, ErrorRepliesWithAnyMessageAreTheirDomDump) {
  std::mt19937 rng(25);
  for (int i = 0; i < 2000; ++i) {
    const json reply = {{"error", {{"code", RandomString(rng)}, {"message", RandomString(rng)}}}};
    JsonText out;
    out.BeginObject().Key("error").BeginObject();
    out.Key("code").String(reply["error"]["code"].get<std::string>());
    out.Key("message").String(reply["error"]["message"].get<std::string>());
    out.EndObject().EndObject();
    ASSERT_EQ(out.text(), Dump(reply)) << "reply " << i;
    ASSERT_EQ(json::parse(out.text()), json::parse(Dump(reply)));
  }
}

TEST(JsonTextTest, AnyFiniteDoubleReadsBackExactlyInNoMoreCharactersThanNlohmanns) {
  // Random bit patterns cover every exponent; Grisu2 (nlohmann) is not always
  // shortest, so its text may be longer or end in another digit: never shorter.
  std::mt19937_64 rng(7);
  int differing = 0, tried = 0;
  while (tried < 200000) {
    const uint64_t bits = rng();
    double v;
    std::memcpy(&v, &bits, sizeof v);
    if (!std::isfinite(v)) continue;
    ++tried;
    const std::string text = NumberText(v), dump = json(v).dump();
    ASSERT_EQ(std::strtod(text.c_str(), nullptr), v) << text;
    ASSERT_EQ(json::parse(text).get<double>(), v) << text;
    ASSERT_TRUE(json::parse(text).is_number_float()) << text;
    ASSERT_LE(text.size(), dump.size()) << text << " against " << dump;
    differing += text != dump;
  }
  EXPECT_LT(differing, tried / 100) << "the layout differs from nlohmann's beyond Grisu2's last digits";
}

TEST(JsonTextTest, ValuesOfFourDecimalsAreNlohmannsTextOrAShorterOneThatReadsBackTheSame) {
  // Rows and headings, the values written most, take a path of their own.
  // Below 10^4 (rows, headings) Grisu2 gives the shortest digits of such
  // values too: the text is nlohmann's byte for byte; towards 10^9 it may
  // give more digits.
  std::mt19937_64 rng(4);
  for (int i = 0; i < 300000; ++i) {
    const int64_t magnitude = i % 3 == 0 ? 100'000 : i % 3 == 1 ? 100'000'000 : 10'000'000'000'000;
    const double v = static_cast<double>(std::uniform_int_distribution<int64_t>(-magnitude, magnitude)(rng)) / 1e4;
    const std::string text = NumberText(v), dump = json(v).dump();
    if (magnitude <= 100'000'000) {
      ASSERT_EQ(text, dump) << "value " << i;
    }
    ASSERT_EQ(std::strtod(text.c_str(), nullptr), v) << text;
    ASSERT_LE(text.size(), dump.size()) << text << " against " << dump;
  }
  for (double v : {0.0001, -0.0001, 0.001, 0.5, -12.0, 99999.9999, 1e9, 123456789.5, 0.00015, 1e-4 + 1e-12}) {
    EXPECT_EQ(NumberText(v), json(v).dump());
  }
}

TEST(JsonTextTest, NumbersAreLaidOutAsNlohmannLaysThemOut) {
  EXPECT_EQ(NumberText(1.0), "1.0");
  EXPECT_EQ(NumberText(-0.0), "-0.0");
  EXPECT_EQ(NumberText(100000.0), "100000.0");
  EXPECT_EQ(NumberText(1e15), "1e+15");
  EXPECT_EQ(NumberText(0.0001), "0.0001");
  EXPECT_EQ(NumberText(1e-5), "1e-05");
  EXPECT_EQ(NumberText(-12.3456), "-12.3456");
  EXPECT_EQ(NumberText(5e-324), "5e-324");
  EXPECT_EQ(NumberText(1.7976931348623157e308), "1.7976931348623157e+308");
}

TEST(JsonTextTest, NonFiniteNumbersAreWrittenAsNullAsNlohmannWritesThem) {
  for (double v : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                   -std::numeric_limits<double>::infinity()}) {
    EXPECT_EQ(NumberText(v), "null");
    EXPECT_EQ(json(v).dump(), "null");
  }
}

TEST(JsonTextTest, CommasSeparateMembersAndElementsOnly) {
  JsonText out;
  out.BeginArray().BeginObject().EndObject().BeginArray().EndArray().Integer(-3).Bool(false).Null().Raw("{\"a\":1}");
  out.BeginObject().Key("k").BeginArray().String("v").EndArray().Key("n").Number(2.5).EndObject().EndArray();
  EXPECT_EQ(out.text(), "[{},[],-3,false,null,{\"a\":1},{\"k\":[\"v\"],\"n\":2.5}]");
}

}  // namespace
}  // namespace mocapnet::server
