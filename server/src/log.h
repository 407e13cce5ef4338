// Structured logging: one line per event, as text (`time level event
// key=value ...`) or as a JSON object per line.
//
// Per-frame and per-request events are logged at debug level only, so the
// default level (info) writes a handful of lines per session, not per frame.
//
// Thread safety: Log() may be called from any thread; each line is written
// with one call, so lines of concurrent events never interleave.
#pragma once

#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "mocapnet/status.h"

namespace mocapnet::server {

enum class LogLevel { kDebug, kInfo, kWarn, kError, kOff };

// "debug", "info", "warn", "error", "off".
Result<LogLevel> ParseLogLevel(std::string_view name);

class Logger {
 public:
  Logger(LogLevel min_level, bool json, std::FILE* out = stderr) : min_(min_level), json_(json), out_(out) {}

  bool Enabled(LogLevel level) const { return level >= min_ && min_ != LogLevel::kOff; }
  // `fields` must be a JSON object; its members follow the event name.
  void Log(LogLevel level, std::string_view event, const nlohmann::json& fields = nlohmann::json::object());

 private:
  LogLevel min_;
  bool json_;
  std::FILE* out_;
  std::mutex mutex_;
};

}  // namespace mocapnet::server
