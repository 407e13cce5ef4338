#include "keypoint_read.h"

#include <cfloat>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <system_error>

namespace mocapnet::keypoint_read {

std::string_view Trim(std::string_view s) {
  constexpr std::string_view kSpace = " \t\r\n\v\f";
  const size_t first = s.find_first_not_of(kSpace);
  if (first == std::string_view::npos) return {};
  return s.substr(first, s.find_last_not_of(kSpace) - first + 1);
}

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

std::string Quote(std::string_view field) {
  constexpr size_t kMax = 32;
  if (field.size() > kMax) return "\"" + std::string(field.substr(0, kMax)) + "...\"";
  return "\"" + std::string(field) + "\"";
}

std::string TypeName(const nlohmann::json& value) {
  const std::string name = value.type_name();
  return (name == "array" || name == "object" ? "an " : "a ") + name;
}

std::string FileName(const std::string& path) { return std::filesystem::path(path).filename().string(); }

Result<std::string> ReadInputFile(const std::string& path) {
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status)) return Status::NotFound(path + ": no such file");
  if (std::filesystem::is_directory(status)) return Status::InvalidArgument(path + ": is a directory, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::IoError(path + ": cannot open for reading");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return Status::IoError(path + ": read failed");
  return text;
}

std::optional<float> FloatOf(const nlohmann::json& value) {
  if (!value.is_number()) return std::nullopt;
  // Checked as a double: converting an out-of-range double to float is
  // undefined behaviour.
  const double d = value.get<double>();
  if (!(std::fabs(d) <= FLT_MAX)) return std::nullopt;
  return static_cast<float>(d);
}

Status NumberAsFloat(const nlohmann::json& value, const std::string& at, float* out) {
  const std::optional<float> f = FloatOf(value);
  if (f) {
    *out = *f;
    return Status::Ok();
  }
  if (!value.is_number()) return Status::InvalidArgument(at + " is " + TypeName(value) + ", expected a number");
  return Status::InvalidArgument(at + " " + value.dump() + " does not fit a float");
}

}  // namespace mocapnet::keypoint_read
