#include "mocapnet/openpose_names.h"

#include <charconv>
#include <climits>
#include <cstdio>
#include <system_error>

namespace mocapnet {

bool IsOpenPoseKeypointsFileName(std::string_view name) {
  return name.size() > kOpenPoseKeypointsSuffix.size() && name.ends_with(kOpenPoseKeypointsSuffix);
}

// Parsed by hand because OpenPose pads to 12 digits, and a run of any length
// must not overflow.
OpenPoseFrameName OpenPoseFrameNumber(std::string_view name) {
  OpenPoseFrameName out;
  if (!IsOpenPoseKeypointsFileName(name)) return out;
  const std::string_view stem = name.substr(0, name.size() - kOpenPoseKeypointsSuffix.size());
  const size_t last = stem.find_last_of("0123456789");
  if (last == std::string_view::npos) return out;
  size_t first = last;
  while (first > 0 && stem[first - 1] >= '0' && stem[first - 1] <= '9') --first;
  std::string_view digits = stem.substr(first, last - first + 1);
  out.has_number = true;
  while (digits.size() > 1 && digits.front() == '0') digits.remove_prefix(1);
  long long value = 0;
  if (digits.size() > 10 ||
      std::from_chars(digits.data(), digits.data() + digits.size(), value).ec != std::errc() ||
      value > INT_MAX) {
    out.fits = false;
    return out;
  }
  out.number = static_cast<int>(value);
  return out;
}

std::string OpenPoseFileName(std::string_view stem, int frame) {
  char digits[16];
  std::snprintf(digits, sizeof digits, "_%012d", frame);
  return std::string(stem) + digits + std::string(kOpenPoseKeypointsSuffix);
}

}  // namespace mocapnet
