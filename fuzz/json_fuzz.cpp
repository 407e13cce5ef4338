// The JSON parse's fast path (core/src/json_fast_parse.h) against
// nlohmann's own parser, on any bytes: whatever the fast path reads,
// nlohmann must read too, to the same value and number kinds, with the same
// callback events; and ParseJson must agree with the document nlohmann
// gives or refuse it.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "json_fast_parse.h"
#include "mocapnet/keypoint_json.h"

using namespace mocapnet;
using json = nlohmann::json;

namespace {

// Events as "depth event value" lines.
json_fast_parse::Keep Recorder(std::vector<std::string>* events) {
  return [events](int depth, json::parse_event_t event, json& parsed) {
    const bool has_value = event == json::parse_event_t::key || event == json::parse_event_t::value;
    events->push_back(std::to_string(depth) + " " + std::to_string(static_cast<int>(event)) + " " +
                      (has_value ? parsed.dump(-1, ' ', false, json::error_handler_t::replace) : ""));
    return true;
  };
}

bool SameKinds(const json& a, const json& b) {
  if (a.type() != b.type() || a.is_number_unsigned() != b.is_number_unsigned()) return false;
  if (a.is_array()) {
    for (size_t i = 0; i < a.size(); ++i) {
      if (!SameKinds(a[i], b[i])) return false;
    }
  }
  if (a.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it) {
      if (!SameKinds(it.value(), b.at(it.key()))) return false;
    }
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> fast_events, nlohmann_events;
  const std::optional<json> fast = json_fast_parse::Parse(text, kMaxJsonDepth + 1, Recorder(&fast_events));
  if (!fast) return 0;
  const json expected = json::parse(text.begin(), text.end(), json::parser_callback_t(Recorder(&nlohmann_events)),
                                    /*allow_exceptions=*/false);
  if (expected.is_discarded() || *fast != expected || !SameKinds(*fast, expected) || fast_events != nlohmann_events) {
    std::abort();  // the fast path read what nlohmann reads otherwise
  }
  Result<json> parsed = ParseJson(text, "fuzz input");
  if (!parsed.ok() || *parsed != expected) std::abort();
  return 0;
}
