#include "mocapnet/keypoint_json.h"

#include <array>
#include <cfloat>
#include <cmath>
#include <exception>
#include <optional>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>

#include "json_fast_parse.h"
#include "keypoint_read.h"

namespace mocapnet {

namespace {

using json = nlohmann::json;
using keypoint_read::FloatOf;
using keypoint_read::NumberAsFloat;
using keypoint_read::TypeName;

constexpr size_t kHandValues = 3 * keypoints::kOpenPoseHandPoints;

// Finds where a malformed document fails: json::parse with exceptions off
// only says that it failed, the SAX interface also says where.
class ErrorLocator : public nlohmann::json_sax<json> {
 public:
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return true; }
  bool key(string_t&) override { return true; }
  bool end_object() override { return true; }
  bool start_array(std::size_t) override { return true; }
  bool end_array() override { return true; }
  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& ex) override {
    position_ = position;
    description_ = ex.what();
    // Drop the "[json.exception.parse_error.101] " prefix.
    const size_t bracket = description_.find("] ");
    if (description_.starts_with("[") && bracket != std::string::npos) description_.erase(0, bracket + 2);
    // The description quotes the last token read, which may be a long string.
    constexpr size_t kMaxDescription = 240;
    if (description_.size() > kMaxDescription) description_ = description_.substr(0, kMaxDescription) + "...";
    return false;  // stop; never throw
  }

  std::optional<size_t> position_;
  std::string description_;
};

// Reads `person[field]` as a flat array of finite numbers whose every third
// value (a confidence) lies in [0, 1]. A missing field reads as empty when
// `required` is false.
Status ReadTriplets(const json& person, const char* field, bool required, const std::string& where,
                    std::vector<float>* out) {
  out->clear();
  const auto it = person.find(field);
  if (it == person.end()) {
    if (required) return Status::InvalidArgument(where + ": no \"" + field + "\" array");
    return Status::Ok();
  }
  if (!it->is_array()) {
    return Status::InvalidArgument(where + " " + field + ": is " + TypeName(*it) + ", expected an array");
  }
  out->reserve(it->size());
  for (size_t i = 0; i < it->size(); ++i) {
    const json& value = (*it)[i];
    const std::optional<float> f = FloatOf(value);
    if (!f || (i % 3 == 2 && (*f < 0.0f || *f > 1.0f))) {
      // The error's context is written only for an error: writing it for
      // every value was a sixth of reading a request (server/README.md,
      // "Where an HTTP request's time goes").
      const std::string at = where + " " + field + "[" + std::to_string(i) + "]";
      float unused = 0;
      MOCAPNET_RETURN_IF_ERROR(NumberAsFloat(value, at, &unused));
      return Status::InvalidArgument(at + " is a confidence of " + value.dump() + ", expected [0, 1]");
    }
    out->push_back(*f);
  }
  return Status::Ok();
}

// OpenPose writes "person_id": [-1] without tracking and [id] with it; a
// bare number is accepted too. Missing or -1: no identity.
Status ReadPersonId(const json& person, const std::string& where, int* id) {
  *id = -1;
  const auto it = person.find("person_id");
  if (it == person.end()) return Status::Ok();
  const json* value = &*it;
  if (value->is_array()) {
    if (value->empty()) return Status::Ok();
    if (value->size() != 1) {
      return Status::InvalidArgument(where + " person_id: has " + std::to_string(value->size()) +
                                     " values, expected one");
    }
    value = &(*value)[0];
  }
  if (!value->is_number_integer() || value->get<std::int64_t>() < -1 ||
      value->get<std::int64_t>() > INT_MAX) {
    return Status::InvalidArgument(where + " person_id: is " + TypeName(*value) +
                                   ", expected an integer >= -1 (-1: no identity)");
  }
  *id = static_cast<int>(value->get<std::int64_t>());
  return Status::Ok();
}

Status ReadPerson(const json& person, const PersonFields& fields, const std::string& where, DetectedPerson* out) {
  if (!person.is_object()) {
    return Status::InvalidArgument(where + ": is " + TypeName(person) + ", expected an object");
  }
  MOCAPNET_RETURN_IF_ERROR(ReadTriplets(person, fields.body, true, where, &out->body));
  MOCAPNET_RETURN_IF_ERROR(ReadPersonId(person, where, &out->detector_id));
  if (out->body.size() % 3 != 0 || !KeypointFormatForPoints(static_cast<int>(out->body.size() / 3), &out->format)) {
    return Status::InvalidArgument(where + " " + fields.body + ": has " + std::to_string(out->body.size()) +
                                   " values, expected " + KeypointFormatSizes(3));
  }
  const std::pair<const char*, std::vector<float>*> hands[] = {{fields.left_hand, &out->left_hand},
                                                               {fields.right_hand, &out->right_hand}};
  for (const auto& [field, values] : hands) {
    MOCAPNET_RETURN_IF_ERROR(ReadTriplets(person, field, false, where, values));
    if (!values->empty() && values->size() != kHandValues) {
      return Status::InvalidArgument(where + " " + field + ": has " + std::to_string(values->size()) +
                                     " values, expected 0 or 63 (21 hand points x 3)");
    }
    if (!values->empty() && KeypointFormatHasHands(out->format)) {
      return Status::InvalidArgument(where + " " + field + ": must be empty when " + fields.body + " holds the " +
                                     std::string(KeypointFormatName(out->format)) +
                                     " points, which include the hands");
    }
  }
  return Status::Ok();
}

Result<KeypointFrame> ReadOpenPoseDocument(const json& doc, const std::string& source) {
  if (!doc.is_object()) {
    return Status::InvalidArgument(source + ": top level is " + TypeName(doc) +
                                   ", expected an object with a \"people\" array");
  }
  const auto people = doc.find("people");
  if (people == doc.end()) return Status::InvalidArgument(source + ": no \"people\" array");
  if (!people->is_array()) {
    return Status::InvalidArgument(source + ": \"people\" is " + TypeName(*people) +
                                   ", expected an array");
  }
  KeypointFrame frame;
  frame.people.resize(people->size());
  for (size_t k = 0; k < people->size(); ++k) {
    MOCAPNET_RETURN_IF_ERROR(ReadPerson((*people)[k], kOpenPoseFields, source + " person " + std::to_string(k),
                                        &frame.people[k]));
  }
  return frame;
}

// The byte offset is nlohmann's count of bytes read when the error was
// found, i.e. the 1-based position of the offending byte.
Status MalformedJson(std::string_view text, const std::string& source) {
  ErrorLocator locator;
  json::sax_parse(text.begin(), text.end(), &locator);
  if (!locator.position_) return Status::InvalidArgument(source + ": malformed JSON");
  return Status::InvalidArgument(source + ": malformed JSON at byte " + std::to_string(*locator.position_) +
                                 ": " + locator.description_);
}

}  // namespace

Result<json> ParseJson(std::string_view text, const std::string& source) { return ParseJson(text, source, {}); }

size_t JsonValueBytes(json::parse_event_t event, const json& parsed) {
  constexpr size_t kValue = sizeof(json), kHeap = 16;  // malloc's overhead per block
  switch (event) {
    case json::parse_event_t::object_start: return kValue + sizeof(json::object_t) + kHeap;
    case json::parse_event_t::array_start: return kValue + sizeof(json::array_t) + kHeap;
    case json::parse_event_t::key: {
      const size_t key = parsed.get_ref<const std::string&>().size();
      return 32 + sizeof(std::string) + kHeap + (key > 15 ? key + 1 + kHeap : 0);  // map node and key
    }
    case json::parse_event_t::value:
      if (!parsed.is_string()) return kValue;
      return kValue + sizeof(std::string) + kHeap + [&] {
        const size_t n = parsed.get_ref<const std::string&>().size();
        return n > 15 ? n + 1 + kHeap : 0;
      }();
    default: return 0;
  }
}

namespace {

// The memory a parsed document holds at its peak: the values kept
// (JsonValueBytes) plus two more copies of the largest array at each depth.
// A growing vector moves its elements into a new buffer while the old one is
// still held, and nlohmann destroys a value by moving its children onto a
// stack of its own, a vector that grows the same way while the array still
// holds them (json.hpp, json_value::destroy). Counting the values alone let
// a 1 MiB array of numbers (12 x allowed) peak at 18 x its size when refused.
class ParseMemory {
 public:
  // The estimate after `event` (nlohmann's callback argument).
  size_t Add(json::parse_event_t event, const json& parsed) {
    using E = json::parse_event_t;
    const bool element = event == E::value || event == E::array_start || event == E::object_start;
    if (element && depth_ > 0 && open_is_array_[depth_ - 1]) {
      size_t& largest = largest_array_[depth_ - 1];
      if (++elements_[depth_ - 1] > largest) largest = elements_[depth_ - 1], ++copy_elements_;
    }
    if ((event == E::array_start || event == E::object_start) && depth_ < kDepths) {
      open_is_array_[depth_] = event == E::array_start;
      elements_[depth_++] = 0;
    }
    if ((event == E::array_end || event == E::object_end) && depth_ > 0) --depth_;
    values_ += JsonValueBytes(event, parsed);
    return values_ + copy_elements_ * 2 * sizeof(json);
  }

 private:
  static constexpr size_t kDepths = kMaxJsonDepth + 1;  // ParseJson stops one level deeper
  size_t depth_ = 0;
  std::array<bool, kDepths> open_is_array_{};
  std::array<size_t, kDepths> elements_{};       // of the open container at each depth
  std::array<size_t, kDepths> largest_array_{};  // the most elements an array at each depth had
  size_t copy_elements_ = 0;                     // the sum of largest_array_
  size_t values_ = 0;
};

}  // namespace

namespace {

// The bounds of one parse, as nlohmann's parser callback: whether to keep
// each value, and after a refusal, which bound refused.
class ParseBounds {
 public:
  explicit ParseBounds(const JsonLimits& limits) : limits_(limits) {}

  bool Keep(int depth, json::parse_event_t event, const json& parsed) {
    const bool opens = event == json::parse_event_t::array_start || event == json::parse_event_t::object_start;
    // `depth` is the number of arrays and objects around the event, so a
    // container starting at depth kMaxJsonDepth is one level too many.
    if (opens && depth >= kMaxJsonDepth) too_deep_ = true;
    if (limits_.max_bytes > 0 && memory_.Add(event, parsed) > limits_.max_bytes) limit_ = JsonLimit::kBytes;
    if (limits_.counted_field && depth == 1 && event == json::parse_event_t::key) {
      in_counted_ = parsed.get_ref<const std::string&>() == limits_.counted_field;
    }
    // An element of the counted array starts at depth 2 (a scalar is a value event there).
    const bool element = depth == 2 && (opens || event == json::parse_event_t::value);
    if (in_counted_ && element && ++counted_ > limits_.max_counted) limit_ = JsonLimit::kCounted;
    return !refused();
  }
  bool refused() const { return too_deep_ || limit_ != JsonLimit::kNone; }
  bool too_deep() const { return too_deep_; }
  JsonLimit limit() const { return limit_; }

 private:
  const JsonLimits& limits_;
  bool too_deep_ = false;
  JsonLimit limit_ = JsonLimit::kNone;
  ParseMemory memory_;
  size_t counted_ = 0;
  bool in_counted_ = false;  // the last key at depth 1 was counted_field
};

}  // namespace

Result<json> ParseJson(std::string_view text, const std::string& source, const JsonLimits& limits, JsonLimit* passed) {
  if (passed) *passed = JsonLimit::kNone;
  {
    // The fast path; whenever it could answer otherwise than nlohmann, it
    // gives up and nlohmann parses below, with bounds counted afresh.
    ParseBounds bounds(limits);
    std::optional<json> fast = json_fast_parse::Parse(
        text, kMaxJsonDepth + 1, [&](int depth, json::parse_event_t event, json& parsed) {
          return bounds.Keep(depth, event, parsed);
        });
    if (fast) return std::move(*fast);
  }
  ParseBounds bounds(limits);
  // Once a bound is passed the parse stops at once (StopParse): returning
  // false for every later value would make nlohmann search the enclosing
  // array for each discarded element, quadratic in the values kept.
  struct StopParse {};
  const json::parser_callback_t keep = [&](int depth, json::parse_event_t event, json& parsed) {
    if (bounds.refused()) throw StopParse{};
    return bounds.Keep(depth, event, parsed);
  };
  json doc;
  try {
    doc = json::parse(text.begin(), text.end(), keep, /*allow_exceptions=*/false);
  } catch (const StopParse&) {
  }
  if (passed) *passed = bounds.limit();
  if (bounds.too_deep()) {
    return Status::InvalidArgument(source + ": JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
  }
  if (bounds.limit() == JsonLimit::kCounted) {
    return Status::ResourceExhausted(source + ": more than " + std::to_string(limits.max_counted) + " elements in \"" +
                                     limits.counted_field + "\"");
  }
  if (bounds.limit() == JsonLimit::kBytes) {
    return Status::ResourceExhausted(source + ": parsed, the document would take more than " +
                                     std::to_string(limits.max_bytes) + " bytes of memory");
  }
  if (doc.is_discarded()) return MalformedJson(text, source);
  return doc;
}

std::string DescribeJsonValue(const json& value) {
  constexpr size_t kMaxChars = 40;
  if (value.is_array()) return "an array of " + std::to_string(value.size()) + " values";
  if (value.is_object()) return "an object of " + std::to_string(value.size()) + " fields";
  if (value.is_string() && value.get_ref<const std::string&>().size() > kMaxChars) {
    return json(value.get_ref<const std::string&>().substr(0, kMaxChars)).dump(-1, ' ', false,
                                                                                json::error_handler_t::replace) + "...";
  }
  return value.dump(-1, ' ', false, json::error_handler_t::replace);
}

Result<DetectedPerson> PersonFromJson(const json& person, const PersonFields& fields, const std::string& where) {
  DetectedPerson out;
  MOCAPNET_RETURN_IF_ERROR(ReadPerson(person, fields, where, &out));
  return out;
}

Result<KeypointFrame> FrameFromOpenPoseJson(const json& doc, const std::string& where) {
  return ReadOpenPoseDocument(doc, where);
}

}  // namespace mocapnet
