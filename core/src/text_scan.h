// Number and whitespace scanning shared by the text readers (BVH, ASF/AMC).
// Internal to the core libraries: not part of the public API.
//
// Thread safety: pure functions.
#pragma once

#include <charconv>
#include <cmath>
#include <string_view>

namespace mocapnet::text {

// Parses one decimal number; accepts a leading '+', rejects NaN and Inf.
inline bool ParseFiniteDouble(std::string_view token, double* value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  return ec == std::errc() && ptr == end && std::isfinite(*value);
}

inline bool IsSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}

// Returns the line of `text` that starts at *pos, without its line end
// ("\n", "\r\n" or "\r"), and moves *pos past it.
inline std::string_view NextLine(std::string_view text, size_t* pos) {
  size_t end = text.find_first_of("\r\n", *pos);
  if (end == std::string_view::npos) end = text.size();
  const std::string_view line = text.substr(*pos, end - *pos);
  *pos = end;
  if (*pos < text.size() && text[*pos] == '\r') ++*pos;
  if (*pos < text.size() && text[*pos] == '\n') ++*pos;
  return line;
}

// Returns the next token of `line` at or after *pos (tokens are separated by
// characters for which `is_separator` is true), or an empty view at the end;
// moves *pos past it.
template <class Separator>
std::string_view NextToken(std::string_view line, size_t* pos, Separator is_separator) {
  while (*pos < line.size() && is_separator(line[*pos])) ++*pos;
  const size_t start = *pos;
  while (*pos < line.size() && !is_separator(line[*pos])) ++*pos;
  return line.substr(start, *pos - start);
}

}  // namespace mocapnet::text
