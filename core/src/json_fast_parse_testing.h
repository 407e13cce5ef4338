// What the JSON fast path's test and fuzz target compare it with nlohmann's
// own parser by: the events a parser callback saw, and the number kinds of
// a value. Testing only.
#pragma once

#include <string>
#include <vector>

#include "json_fast_parse.h"

namespace mocapnet::json_fast_parse::testing {

// A callback (accepting every event) that appends "depth event value" to
// `events`, the value being the key or value dumped (invalid UTF-8 replaced).
inline Keep EventRecorder(std::vector<std::string>* events) {
  return [events](int depth, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    using Event = nlohmann::json::parse_event_t;
    std::string line = std::to_string(depth);  // appended, not added: GCC 12's -Wrestrict misfires on a + b + c
    line += ' ';
    line += std::to_string(static_cast<int>(event));
    line += ' ';
    if (event == Event::key || event == Event::value) {
      line += parsed.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    }
    events->push_back(std::move(line));
    return true;
  };
}

// Whether a and b, equal values, hold the same kinds everywhere (a double
// 1.0 equals the integer 1; an unsigned 1 equals a signed 1).
inline bool SameNumberKinds(const nlohmann::json& a, const nlohmann::json& b) {
  if (a.type() != b.type() || a.is_number_unsigned() != b.is_number_unsigned()) return false;
  if (a.is_array()) {
    for (size_t i = 0; i < a.size(); ++i) {
      if (!SameNumberKinds(a[i], b[i])) return false;
    }
  }
  if (a.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it) {
      if (!SameNumberKinds(it.value(), b.at(it.key()))) return false;
    }
  }
  return true;
}

}  // namespace mocapnet::json_fast_parse::testing
