#include "json_fast_parse.h"

#include <simdjson.h>

#include <string>
#include <utility>

namespace mocapnet::json_fast_parse {

namespace {

using json = nlohmann::json;
using Event = json::parse_event_t;

// Builds `element` as nlohmann would, reporting its events to `keep`;
// false when `keep` refused one (the value is then incomplete).
class Builder {
 public:
  explicit Builder(const Keep& keep) : keep_(keep) {}

  bool Build(simdjson::dom::element element, int depth, json* out) {
    using Type = simdjson::dom::element_type;
    switch (element.type()) {
      case Type::OBJECT: return BuildObject(element.get_object().value_unsafe(), depth, out);
      case Type::ARRAY: return BuildArray(element.get_array().value_unsafe(), depth, out);
      case Type::INT64: {
        const std::int64_t v = element.get_int64().value_unsafe();
        *out = v >= 0 ? json(static_cast<std::uint64_t>(v)) : json(v);  // nlohmann: unsigned unless negative
        break;
      }
      case Type::UINT64: *out = element.get_uint64().value_unsafe(); break;
      case Type::DOUBLE: *out = element.get_double().value_unsafe(); break;
      case Type::STRING: *out = std::string(element.get_string().value_unsafe()); break;
      case Type::BOOL: *out = element.get_bool().value_unsafe(); break;
      case Type::NULL_VALUE: *out = nullptr; break;
    }
    return keep_(depth, Event::value, *out);
  }

 private:
  bool BuildObject(simdjson::dom::object object, int depth, json* out) {
    json start(json::value_t::discarded);  // what nlohmann passes with a start event
    if (!keep_(depth, Event::object_start, start)) return false;
    *out = json::object();
    for (simdjson::dom::key_value_pair field : object) {
      json key = std::string(field.key);
      if (!keep_(depth + 1, Event::key, key)) return false;
      json value;
      if (!Build(field.value, depth + 1, &value)) return false;
      (*out)[key.get_ref<const std::string&>()] = std::move(value);  // a repeated key: the last wins, as in nlohmann
    }
    return keep_(depth, Event::object_end, *out);
  }

  bool BuildArray(simdjson::dom::array array, int depth, json* out) {
    json start(json::value_t::discarded);
    if (!keep_(depth, Event::array_start, start)) return false;
    *out = json::array();
    json::array_t& elements = out->get_ref<json::array_t&>();
    elements.reserve(array.size());
    for (simdjson::dom::element element : array) {
      json value;
      if (!Build(element, depth + 1, &value)) return false;
      elements.push_back(std::move(value));
    }
    return keep_(depth, Event::array_end, *out);
  }

  const Keep& keep_;
};

// Whether the text may hold the integer -0, which nlohmann reads as a signed
// integer and simdjson as 0 (which this path makes unsigned, as nlohmann
// does every other non-negative integer). Rare: such texts go to nlohmann.
// A "-0" after 'e' or 'E' is an exponent's sign (a reply's 3.1e-05 ms), not
// a number's: those texts stay on this path.
bool MayHoldMinusZero(std::string_view text) {
  for (size_t at = text.find("-0"); at != std::string_view::npos; at = text.find("-0", at + 2)) {
    if (at > 0 && (text[at - 1] == 'e' || text[at - 1] == 'E')) continue;  // an exponent (3.1e-05), not a number
    const char next = at + 2 < text.size() ? text[at + 2] : ' ';
    if (next != '.' && next != 'e' && next != 'E') return true;
  }
  return false;
}

}  // namespace

std::optional<json> Parse(std::string_view text, int max_depth, const Keep& keep) {
  if (text.size() > kFastParseMaxBytes || MayHoldMinusZero(text)) return std::nullopt;
  simdjson::dom::parser parser;
  if (parser.allocate(text.size(), static_cast<size_t>(max_depth)) != simdjson::SUCCESS) return std::nullopt;
  simdjson::dom::element root;
  if (parser.parse(text.data(), text.size()).get(root) != simdjson::SUCCESS) return std::nullopt;
  json out;
  if (!Builder(keep).Build(root, 0, &out)) return std::nullopt;
  return out;
}

}  // namespace mocapnet::json_fast_parse
