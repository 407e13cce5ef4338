#include "json_text.h"

#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>

namespace mocapnet::server {

namespace {

// A value of at most 4 decimals below 1e9 in magnitude (rows, headings, most
// times), written from its integer count of 1e-4 without std::to_chars:
// n / 1e4 in double arithmetic is the correctly rounded n x 10^-4, so the
// text of n x 10^-4 reads back as `value`; and it is the shortest that
// does, since two such decimals differ by 1e-4 or more, far beyond the
// spacing of doubles below 1e9 (1.2e-7). nlohmann lays such a value out as
// a decimal (at least 1e-4: no exponent). False: not such a value.
bool AppendFourDecimals(double value, std::string* out) {
  if (!(std::fabs(value) < 1e9)) return false;
  const long long n = std::llround(value * 1e4);
  if (static_cast<double>(n) / 1e4 != value) return false;
  char buf[32];
  char* o = buf;
  if (n < 0) *o++ = '-';
  const unsigned long long count = static_cast<unsigned long long>(n < 0 ? -n : n);
  o = std::to_chars(o, buf + sizeof buf, count / 10000).ptr;
  *o++ = '.';
  unsigned fraction = static_cast<unsigned>(count % 10000);
  if (fraction == 0) {
    *o++ = '0';
  } else {
    int digits = 4;
    for (; fraction % 10 == 0; fraction /= 10) --digits;
    for (int i = digits - 1; i >= 0; --i, fraction /= 10) o[i] = static_cast<char>('0' + fraction % 10);
    o += digits;
  }
  out->append(buf, o);
  return true;
}

}  // namespace

void AppendJsonNumber(double value, std::string* out) {
  if (!std::isfinite(value)) {
    out->append("null");
    return;
  }
  if (value == 0) {
    out->append(std::signbit(value) ? "-0.0" : "0.0");
    return;
  }
  if (AppendFourDecimals(value, out)) return;
  // The shortest digits: [-]d[.ddd]e(+|-)dd[d].
  char sci[32];
  const char* const end = std::to_chars(sci, sci + sizeof sci, value, std::chars_format::scientific).ptr;
  const char* p = sci;
  char buf[48];
  char* o = buf;
  if (*p == '-') *o++ = *p++;
  char digits[24];
  int k = 0;  // digits
  for (; *p != 'e'; ++p) {
    if (*p != '.') digits[k++] = *p;
  }
  ++p;
  const bool negative_exponent = *p == '-';
  int exponent = 0;
  std::from_chars(p + 1, end, exponent);
  if (negative_exponent) exponent = -exponent;
  // nlohmann's layout (detail::dtoa_impl::format_buffer, min_exp -4, max_exp 15):
  // the value is 0.digits x 10^n.
  constexpr int kMinExp = -4, kMaxExp = 15;
  const int n = exponent + 1;
  auto copy = [&o](const char* from, int count) {
    for (int i = 0; i < count; ++i) *o++ = from[i];
  };
  if (k <= n && n <= kMaxExp) {
    copy(digits, k);
    for (int i = k; i < n; ++i) *o++ = '0';
    *o++ = '.';
    *o++ = '0';
  } else if (0 < n && n <= kMaxExp) {
    copy(digits, n);
    *o++ = '.';
    copy(digits + n, k - n);
  } else if (kMinExp < n && n <= 0) {
    *o++ = '0';
    *o++ = '.';
    for (int i = 0; i < -n; ++i) *o++ = '0';
    copy(digits, k);
  } else {
    *o++ = digits[0];
    if (k > 1) {
      *o++ = '.';
      copy(digits + 1, k - 1);
    }
    *o++ = 'e';
    int e = n - 1;
    *o++ = e < 0 ? '-' : '+';
    e = std::abs(e);
    if (e >= 100) *o++ = static_cast<char>('0' + e / 100);
    *o++ = static_cast<char>('0' + e / 10 % 10);
    *o++ = static_cast<char>('0' + e % 10);
  }
  out->append(buf, o);
}

void AppendJsonString(std::string_view value, std::string* out) {
  for (const char c : value) {
    if (c < 0x20 || c > 0x7E || c == '"' || c == '\\') {  // char is signed: bytes >= 0x80 are negative
      out->append(nlohmann::json(std::string(value)).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
      return;
    }
  }
  out->push_back('"');
  out->append(value);
  out->push_back('"');
}

void JsonText::BeforeValue() {
  if (after_value_) out_.push_back(',');
  after_value_ = true;
}

JsonText& JsonText::Open(char bracket) {
  BeforeValue();
  out_.push_back(bracket);
  after_value_ = false;
  return *this;
}

JsonText& JsonText::Close(char bracket) {
  out_.push_back(bracket);
  after_value_ = true;
  return *this;
}

JsonText& JsonText::Key(std::string_view key) {
  BeforeValue();
  AppendJsonString(key, &out_);
  out_.push_back(':');
  after_value_ = false;
  return *this;
}

JsonText& JsonText::String(std::string_view value) {
  BeforeValue();
  AppendJsonString(value, &out_);
  return *this;
}

JsonText& JsonText::Number(double value) {
  BeforeValue();
  AppendJsonNumber(value, &out_);
  return *this;
}

JsonText& JsonText::Integer(int64_t value) {
  BeforeValue();
  char buf[24];
  out_.append(buf, std::to_chars(buf, buf + sizeof buf, value).ptr);
  return *this;
}

JsonText& JsonText::Bool(bool value) {
  BeforeValue();
  out_.append(value ? "true" : "false");
  return *this;
}

JsonText& JsonText::Null() {
  BeforeValue();
  out_.append("null");
  return *this;
}

JsonText& JsonText::Raw(std::string_view json_text) {
  BeforeValue();
  out_.append(json_text);
  return *this;
}

}  // namespace mocapnet::server
