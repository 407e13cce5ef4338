#include "mocapnet/proportions.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <vector>

#include "mocapnet/bvh.h"

namespace mocapnet {

namespace {

struct Segment {
  std::string_view name;
  std::vector<const char*> joints;  // whose offset from their parent is the segment
};

const std::array<Segment, kProportionSegments>& Segments() {
  static const std::array<Segment, kProportionSegments> segments = {{
      {"spine", {"abdomen", "chest", "neck"}},
      {"neck", {"head"}},
      {"shoulder_width", {"rShldr", "lShldr"}},
      {"upper_arm", {"rForeArm", "lForeArm"}},
      {"forearm", {"rHand", "lHand"}},
      {"hip_width", {"rButtock", "lButtock"}},
      {"thigh", {"rShin", "lShin"}},
      {"shin", {"rFoot", "lFoot"}},
  }};
  return segments;
}

std::string Number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", v);
  return text;
}

std::string SegmentNames() {
  std::string out;
  for (const Segment& s : Segments()) out += (out.empty() ? "" : ", ") + std::string(s.name);
  return out;
}

int FindSegment(std::string_view name) {
  for (int s = 0; s < kProportionSegments; ++s) {
    if (Segments()[s].name == name) return s;
  }
  return -1;
}

Status CheckFactor(int segment, double v) {
  if (!(std::isfinite(v) && v >= kMinProportion && v <= kMaxProportion)) {
    return Status::InvalidArgument("proportions." + std::string(Segments()[segment].name) + " must be in [" +
                                   Number(kMinProportion) + ", " + Number(kMaxProportion) + "], got " + Number(v));
  }
  return Status::Ok();
}

}  // namespace

bool BodyProportions::canonical() const {
  for (double f : factors) {
    if (f != 1.0) return false;
  }
  return true;
}

std::string_view ProportionSegmentName(int segment) { return Segments()[segment].name; }

int ProportionSegmentOfJoint(int joint) {
  static const std::vector<int> of_joint = [] {
    const Armature& a = CanonicalArmature();
    std::vector<int> out(a.joint_count(), -1);
    for (int s = 0; s < kProportionSegments; ++s) {
      for (const char* name : Segments()[s].joints) out[a.FindJoint(name)] = s;
    }
    return out;
  }();
  return joint >= 0 && joint < static_cast<int>(of_joint.size()) ? of_joint[joint] : -1;
}

Armature ScaledArmature(const BodyProportions& proportions) {
  Armature a = CanonicalArmature();
  for (int j = 0; j < a.joint_count(); ++j) {
    const int s = ProportionSegmentOfJoint(j);
    if (s >= 0) a.offsets[j] *= proportions.factors[s];
  }
  return a;
}

Status ValidateBodyProportions(const BodyProportions& proportions) {
  for (int s = 0; s < kProportionSegments; ++s) MOCAPNET_RETURN_IF_ERROR(CheckFactor(s, proportions.factors[s]));
  return Status::Ok();
}

Result<BodyProportions> ParseBodyProportions(std::string_view text) {
  BodyProportions out;
  std::array<bool, kProportionSegments> seen{};
  if (text.empty()) return Status::InvalidArgument("proportions: empty list (expected e.g. thigh=1.1,shin=1.05)");
  while (!text.empty()) {
    const size_t comma = text.find(',');
    const std::string_view item = text.substr(0, comma);
    text = comma == std::string_view::npos ? std::string_view() : text.substr(comma + 1);
    const size_t equals = item.find('=');
    const std::string name(item.substr(0, equals));
    const int s = FindSegment(name);
    if (s < 0) {
      return Status::InvalidArgument("proportions: unknown segment '" + name.substr(0, 40) + "' (expected " +
                                     SegmentNames() + ")");
    }
    if (seen[s]) return Status::InvalidArgument("proportions." + name + " given twice");
    seen[s] = true;
    const std::string_view value = equals == std::string_view::npos ? std::string_view() : item.substr(equals + 1);
    double v = 0;
    const auto [end, error] = std::from_chars(value.data(), value.data() + value.size(), v);
    if (value.empty() || error != std::errc() || end != value.data() + value.size()) {
      return Status::InvalidArgument("proportions." + name + ": '" + std::string(value.substr(0, 40)) +
                                     "' is not a number");
    }
    MOCAPNET_RETURN_IF_ERROR(CheckFactor(s, v));
    out.factors[s] = v;
  }
  return out;
}

std::string FormatBodyProportions(const BodyProportions& proportions) {
  std::string out;
  for (int s = 0; s < kProportionSegments; ++s) {
    char value[32];
    std::snprintf(value, sizeof value, "%.3f", proportions.factors[s]);
    out += (s ? "," : "") + std::string(Segments()[s].name) + "=" + value;
  }
  return out;
}

Result<BodyProportions> ReadBodyProportionsFile(const std::string& path) {
  Result<std::string> text = ReadWholeFile(path);
  if (!text.ok()) return text.status();
  const nlohmann::json j = nlohmann::json::parse(*text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return Status::InvalidArgument(path + ": not a JSON object of segment factors (e.g. {\"thigh\": 1.1})");
  }
  BodyProportions out;
  for (const auto& [key, value] : j.items()) {
    const int s = FindSegment(key);
    if (s < 0) {
      return Status::InvalidArgument(path + ": unknown segment '" + key.substr(0, 40) + "' (expected " +
                                     SegmentNames() + ")");
    }
    if (!value.is_number()) return Status::InvalidArgument(path + ": proportions." + key + " is not a number");
    if (Status st = CheckFactor(s, value.get<double>()); !st.ok()) return st.WithContext(path);
    out.factors[s] = value.get<double>();
  }
  return out;
}

}  // namespace mocapnet
