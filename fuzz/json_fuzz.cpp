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
#include "json_fast_parse_testing.h"
#include "mocapnet/keypoint_json.h"

using namespace mocapnet;
using json = nlohmann::json;

using json_fast_parse::testing::EventRecorder;
using json_fast_parse::testing::SameNumberKinds;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> fast_events, nlohmann_events;
  const std::optional<json> fast = json_fast_parse::Parse(text, kMaxJsonDepth + 1, EventRecorder(&fast_events));
  if (!fast) return 0;
  const json expected = json::parse(text.begin(), text.end(), json::parser_callback_t(EventRecorder(&nlohmann_events)),
                                    /*allow_exceptions=*/false);
  if (expected.is_discarded() || *fast != expected || !SameNumberKinds(*fast, expected) || fast_events != nlohmann_events) {
    std::abort();  // the fast path read what nlohmann reads otherwise
  }
  Result<json> parsed = ParseJson(text, "fuzz input");
  if (!parsed.ok() || *parsed != expected) std::abort();
  return 0;
}
