// JsonText: a JSON document written as text directly, without building an
// nlohmann::json value and dumping it (the hot replies: Service::Estimate).
//
// The text is the one nlohmann's dump(-1, ' ', false,
// error_handler_t::replace) gives for the same document, byte for byte,
// when the caller writes object keys in sorted order (the DOM's std::map
// order; keys are not sorted here):
//   * doubles: the shortest digits that read back as the same double
//     (std::to_chars), laid out as nlohmann lays them: "1.0" for an integral
//     value, "0.0001", "1e-05", "1e+16", "-0.0"; NaN and infinities as null,
//     as nlohmann writes them (a reader never sees a non-finite number);
//   * integers as integers, true, false, null;
//   * strings: printable ASCII without '"' or '\' as is; any other string
//     (escapes, control characters, UTF-8, invalid UTF-8 replaced by
//     U+FFFD) through nlohmann's own serializer.
// nlohmann's Grisu2 gives more digits than the shortest for a few doubles
// (JsonTextTest); the text then differs from its dump in those digits only,
// and reads back as the same double.
//
// Commas are the writer's: a key or value after a complete value gets one.
// The caller balances Begin/End and gives every object member a Key().
//
// Thread safety: one writer per thread.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace mocapnet::server {

class JsonText {
 public:
  JsonText& BeginObject() { return Open('{'); }
  JsonText& EndObject() { return Close('}'); }
  JsonText& BeginArray() { return Open('['); }
  JsonText& EndArray() { return Close(']'); }
  // An object member's key; its value follows.
  JsonText& Key(std::string_view key);
  JsonText& String(std::string_view value);
  JsonText& Number(double value);
  JsonText& Integer(int64_t value);
  JsonText& Bool(bool value);
  JsonText& Null();
  // A complete JSON value already written as text (a dump), as is.
  JsonText& Raw(std::string_view json_text);

  const std::string& text() const { return out_; }
  std::string Take() { return std::move(out_); }
  void Reserve(size_t bytes) { out_.reserve(bytes); }

 private:
  void BeforeValue();
  JsonText& Open(char bracket);
  JsonText& Close(char bracket);
  std::string out_;
  bool after_value_ = false;  // the last thing written was a complete value: the next key or value needs a comma
};

// `value` as JsonText::Number writes it, appended to `out`.
void AppendJsonNumber(double value, std::string* out);
// `value` as a JSON string (quotes included), as JsonText::String writes it, appended to `out`.
void AppendJsonString(std::string_view value, std::string* out);

}  // namespace mocapnet::server
