#include "log.h"

#include <chrono>
#include <ctime>

namespace mocapnet::server {

namespace {

constexpr const char* kLevelNames[] = {"debug", "info", "warn", "error", "off"};

// "2026-12-13T14:05:09.123Z": UTC, millisecond resolution.
std::string Timestamp() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t seconds = std::chrono::system_clock::to_time_t(now);
  const long millis = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char text[64];
  std::snprintf(text, sizeof text, "%04d-%02d-%02dT%02d:%02d:%02d.%03ldZ", utc.tm_year + 1900, utc.tm_mon + 1,
                utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec, millis);
  return text;
}

}  // namespace

Result<LogLevel> ParseLogLevel(std::string_view name) {
  for (int i = 0; i <= static_cast<int>(LogLevel::kOff); ++i) {
    if (name == kLevelNames[i]) return static_cast<LogLevel>(i);
  }
  return Status::InvalidArgument("unknown log level '" + std::string(name) + "' (debug, info, warn, error, off)");
}

void Logger::Log(LogLevel level, std::string_view event, const nlohmann::json& fields) {
  if (!Enabled(level)) return;
  std::string line;
  if (json_) {
    nlohmann::json record = {{"time", Timestamp()}, {"level", kLevelNames[static_cast<int>(level)]}, {"event", event}};
    for (const auto& [key, value] : fields.items()) record[key] = value;
    line = record.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  } else {
    line = Timestamp() + " " + kLevelNames[static_cast<int>(level)] + " " + std::string(event);
    for (const auto& [key, value] : fields.items()) {
      const std::string text = value.is_string() ? value.get<std::string>()
                                                 : value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
      const bool quote = text.empty() || text.find_first_of(" \"=") != std::string::npos;
      line += " " + key + "=" + (quote ? nlohmann::json(text).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) : text);
    }
  }
  line += '\n';
  std::lock_guard<std::mutex> lock(mutex_);
  std::fwrite(line.data(), 1, line.size(), out_);
  std::fflush(out_);
}

}  // namespace mocapnet::server
