#include "request.h"

#include <cmath>

#include "mocapnet/keypoint_json.h"

namespace mocapnet::server {

namespace {

std::string TypeName(const json& value) {
  const std::string name = value.type_name();
  return (name == "array" || name == "object" ? "an " : "a ") + name;
}

std::string Bound(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

const json* FindField(const json& request, const char* name) {
  const auto it = request.find(name);
  return it == request.end() ? nullptr : &*it;
}

// The people of one frame: a person, or the "people" of a frame of several.
Status PeopleOfFrame(const json& frame, const std::string& where, std::vector<DetectedPerson>* out, bool* several) {
  out->clear();
  *several = false;
  if (!frame.is_object()) return Status::InvalidArgument(where + " is " + TypeName(frame) + ", expected an object");
  const auto people = frame.find("people");
  if (people == frame.end()) {
    Result<DetectedPerson> person = PersonFromJson(frame, kRequestPersonFields, where);
    if (!person.ok()) return person.status();
    out->push_back(std::move(*person));
    return Status::Ok();
  }
  *several = true;
  if (!people->is_array()) {
    return Status::InvalidArgument(where + " \"people\" is " + TypeName(*people) + ", expected an array");
  }
  if (people->size() > static_cast<size_t>(kMaxPeoplePerFrame)) {
    return Status::InvalidArgument(where + " has " + std::to_string(people->size()) + " people; at most " +
                                   std::to_string(kMaxPeoplePerFrame) + " per frame");
  }
  for (size_t k = 0; k < people->size(); ++k) {
    const json& p = (*people)[k];
    const PersonFields& fields = p.is_object() && p.contains("body") ? kRequestPersonFields : kOpenPoseFields;
    Result<DetectedPerson> person = PersonFromJson(p, fields, where + " person " + std::to_string(k));
    if (!person.ok()) return person.status();
    out->push_back(std::move(*person));
  }
  return Status::Ok();
}

// "frame" for a single frame, else "frames[i]".
std::string FrameWhere(size_t i, size_t count) {
  return count == 1 ? std::string("frame") : "frames[" + std::to_string(i) + "]";
}

}  // namespace

Result<double> NumberField(const json& request, const char* name, double lo, double hi,
                           std::optional<double> fallback) {
  const json* value = FindField(request, name);
  if (!value) {
    if (fallback) return *fallback;
    return Status::InvalidArgument(std::string("missing field \"") + name + "\"");
  }
  if (!value->is_number()) {
    return Status::InvalidArgument(std::string("\"") + name + "\" is " + TypeName(*value) + ", expected a number");
  }
  const double v = value->get<double>();
  if (!std::isfinite(v) || v < lo || v > hi) {
    return Status::InvalidArgument(std::string("\"") + name + "\" is " + value->dump() + ", expected a number in [" +
                                   Bound(lo) + ", " + Bound(hi) + "]");
  }
  return v;
}

Result<int> IntegerField(const json& request, const char* name, long lo, long hi, std::optional<int> fallback) {
  Result<double> v = NumberField(request, name, static_cast<double>(lo), static_cast<double>(hi),
                                 fallback ? std::optional<double>(*fallback) : std::nullopt);
  if (!v.ok()) return v.status();
  if (*v != std::floor(*v)) {
    return Status::InvalidArgument(std::string("\"") + name + "\" is " + request.at(name).dump() +
                                   ", expected a whole number");
  }
  return static_cast<int>(*v);
}

Result<std::vector<const json*>> FrameValues(const json& request) {
  const json* frames = FindField(request, "frames");
  const json* frame = FindField(request, "frame");
  if (frames && frame) return Status::InvalidArgument("give either \"frames\" or \"frame\", not both");
  if (frame) return std::vector<const json*>{frame};
  if (!frames) return Status::InvalidArgument("missing field \"frames\" (a list of frames) or \"frame\"");
  if (!frames->is_array()) {
    return Status::InvalidArgument("\"frames\" is " + TypeName(*frames) + ", expected an array of frames");
  }
  if (frames->empty()) return Status::InvalidArgument("\"frames\" is empty");
  std::vector<const json*> out;
  out.reserve(frames->size());
  for (const json& f : *frames) out.push_back(&f);
  return out;
}

Result<TemporalOptions> TemporalField(const json& request, const TemporalOptions& defaults) {
  TemporalOptions options = defaults;
  const json* temporal = FindField(request, "temporal");
  if (!temporal) return options;
  if (!temporal->is_object()) {
    return Status::InvalidArgument("\"temporal\" is " + TypeName(*temporal) + ", expected an object");
  }
  for (const auto& [field, value] : temporal->items()) {
    std::string text;
    if (value.is_string()) text = value.get<std::string>();
    else if (value.is_number()) text = value.dump();
    else return Status::InvalidArgument("temporal \"" + field.substr(0, 64) + "\" is " + TypeName(value) +
                                        ", expected a number or a string");
    if (Status s = SetTemporalOption(field, text, &options); !s.ok()) return s.WithContext("temporal");
  }
  return options;
}

namespace {
constexpr std::string_view kRefinePrefix = "refine.";

// The option value of a JSON scalar ("on" for true), or the error naming `where`.
Result<std::string> OptionText(const json& value, const std::string& where) {
  if (value.is_boolean()) return std::string(value.get<bool>() ? "on" : "off");
  if (value.is_string()) return value.get<std::string>();
  if (value.is_number()) return value.dump();
  return Status::InvalidArgument(where + " is " + TypeName(value) + ", expected a number, a string or a boolean");
}
}  // namespace

Result<RefineOptions> RefineField(const json& request) {
  RefineOptions options;
  const json* refine = FindField(request, "refine");
  if (!refine) return options;
  if (!refine->is_object()) {
    Result<std::string> text = OptionText(*refine, "\"refine\"");
    if (!text.ok()) return text.status();
    MOCAPNET_RETURN_IF_ERROR(SetRefineOption("refine", *text, &options));
    return options;
  }
  for (const auto& [key, value] : refine->items()) {
    Result<std::string> text = OptionText(value, "refine \"" + key.substr(0, 64) + "\"");
    if (!text.ok()) return text.status();
    const std::string field = key == "enabled" ? "refine" : std::string(kRefinePrefix) + key;
    if (Status s = SetRefineOption(field, *text, &options); !s.ok()) return s;
  }
  return options;
}

std::string ProportionsRequest::Describe() const {
  if (estimate) return "auto";
  return given.canonical() ? "off" : FormatBodyProportions(given);
}

json ProportionsJson(const ProportionsRequest& asked) {
  if (asked.estimate) return "auto";
  if (asked.given.canonical()) return "off";
  return asked.given.factors;
}

Result<ProportionsRequest> ProportionsField(const json& request, bool refine_enabled) {
  ProportionsRequest out;
  const json* value = FindField(request, "proportions");
  if (!value) return out;
  if (value->is_string() && (*value == "off" || *value == "auto")) {
    out.estimate = *value == "auto";
  } else if (value->is_array()) {
    if (value->size() != kProportionSegments) {
      return Status::InvalidArgument("\"proportions\" has " + std::to_string(value->size()) + " factors, expected " +
                                     std::to_string(kProportionSegments) + " (spine, neck, shoulder_width, upper_arm, "
                                     "forearm, hip_width, thigh, shin)");
    }
    for (int k = 0; k < kProportionSegments; ++k) {
      const json& f = (*value)[k];
      if (!f.is_number()) {
        return Status::InvalidArgument("\"proportions\" [" + std::to_string(k) + "] (" +
                                       std::string(ProportionSegmentName(k)) + ") is " + DescribeJsonValue(f) +
                                       ", expected a number");
      }
      out.given.factors[k] = f.get<double>();
    }
    if (Status s = ValidateBodyProportions(out.given); !s.ok()) return s;
  } else {
    return Status::InvalidArgument("\"proportions\" is " + DescribeJsonValue(*value) + ", expected \"off\", \"auto\" or an array of " +
                                   std::to_string(kProportionSegments) + " factors");
  }
  if (!refine_enabled && out.Describe() != "off") {
    return Status::InvalidArgument("\"proportions\" " + out.Describe() + " changes only the refinement: it needs \"refine\" on");
  }
  return out;
}

Result<bool> FloorField(const json& request, bool absent) {
  const json* floor = FindField(request, "floor");
  if (!floor) return absent;
  if (floor->is_boolean()) return floor->get<bool>();
  if (floor->is_string() && (*floor == "on" || *floor == "off")) return *floor == "on";
  return Status::InvalidArgument("\"floor\" is " + (floor->is_string() ? "'" + floor->get<std::string>().substr(0, 40) + "'" : TypeName(*floor)) +
                                 ", expected true, false, \"on\" or \"off\"");
}

json RefineJson(const RefineOptions& options) {
  json out = json::object();
  for (std::string_view field : RefineOptionFields()) {
    const std::string value = RefineOptionValue(options, field);
    const std::string key = field == "refine" ? "enabled" : std::string(field.substr(kRefinePrefix.size()));
    if (field == "refine") {
      out[key] = options.enabled;
      continue;
    }
    const json number = json::parse(value, nullptr, false);
    out[key] = number.is_number() ? number : json(value);
  }
  return out;
}

json TemporalJson(const TemporalOptions& options) {
  json out = json::object();
  for (std::string_view field : TemporalOptionFields()) {
    const std::string value = TemporalOptionValue(options, field);
    const json number = json::parse(value, nullptr, false);
    out[std::string(field)] = number.is_number() ? number : json(value);
  }
  return out;
}

Result<std::optional<KeypointFormat>> FormatField(const json& request) {
  const json* value = FindField(request, "format");
  if (!value) return std::optional<KeypointFormat>();
  KeypointFormat format;
  if (!value->is_string() || !ParseKeypointFormat(value->get<std::string>(), &format)) {
    return Status::InvalidArgument("\"format\" is " + DescribeJsonValue(*value) + ", expected one of " +
                                   KeypointFormatNames());
  }
  return std::optional<KeypointFormat>(format);
}

Result<Coordinates> CoordinatesField(const json& request) {
  const json* value = FindField(request, "coordinates");
  Coordinates coordinates = Coordinates::kAuto;
  if (value && (!value->is_string() || !ParseCoordinates(value->get<std::string>(), &coordinates))) {
    return Status::InvalidArgument("\"coordinates\" is " + DescribeJsonValue(*value) +
                                   ", expected \"auto\", \"normalized\" or \"pixels\"");
  }
  return coordinates;
}

namespace {

// Range checks are Camera's; here only that each value is a number.
Result<Camera> FovCamera(const json& camera, int width, int height) {
  if (camera.size() != 1) return Status::InvalidArgument("give either \"fov\" or fx, fy, cx and cy, not both");
  Result<double> fov = NumberField(camera, "fov", -1e300, 1e300);
  if (!fov.ok()) return fov.status();
  return Camera::WithFov(width, height, *fov);
}

Result<Camera> IntrinsicsCamera(const json& camera, int width, int height) {
  double v[4];
  const char* names[4] = {"fx", "fy", "cx", "cy"};
  for (int i = 0; i < 4; ++i) {
    Result<double> n = NumberField(camera, names[i], -1e300, 1e300);
    if (!n.ok()) return n.status().WithContext("without \"fov\", fx, fy, cx and cy are all needed");
    v[i] = *n;
  }
  return Camera::WithIntrinsics(width, height, v[0], v[1], v[2], v[3]);
}

}  // namespace

Result<Camera> CameraField(const json& request, int width, int height) {
  const json* camera = FindField(request, "camera");
  if (!camera) return Camera::ForFrame(width, height);
  if (!camera->is_object()) {
    return Status::InvalidArgument("\"camera\" is " + TypeName(*camera) +
                                   ", expected an object: {\"fov\": degrees} or {\"fx\", \"fy\", \"cx\", \"cy\"}");
  }
  for (const auto& [field, value] : camera->items()) {
    if (field != "fov" && field != "fx" && field != "fy" && field != "cx" && field != "cy") {
      return Status::InvalidArgument("camera \"" + field.substr(0, 40) + "\" is not a camera field (fov, fx, fy, cx, cy)");
    }
  }
  Result<Camera> out = camera->contains("fov") ? FovCamera(*camera, width, height)
                                               : IntrinsicsCamera(*camera, width, height);
  if (!out.ok()) return out.status().WithContext("camera");
  return out;
}

Result<DetectionFrames> ParseDetections(const std::vector<const json*>& frames, const FrameReading& reading) {
  // Every person first: the coordinate rule looks at the whole request.
  std::vector<KeypointFrame> people(frames.size());
  std::vector<bool> several(frames.size());
  std::vector<const DetectedPerson*> found;
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string where = FrameWhere(i, frames.size());
    bool many = false;
    MOCAPNET_RETURN_IF_ERROR(PeopleOfFrame(*frames[i], where, &people[i].people, &many));
    several[i] = many;
    for (size_t k = 0; k < people[i].people.size(); ++k) {
      const DetectedPerson& person = people[i].people[k];
      if (reading.format && person.format != *reading.format) {
        return Status::InvalidArgument(where + (many ? " person " + std::to_string(k) : std::string()) + " body has " +
                                       std::to_string(person.body.size()) + " values, but \"format\" " +
                                       std::string(KeypointFormatName(*reading.format)) + " has " +
                                       std::to_string(3 * KeypointFormatPoints(*reading.format)));
      }
    }
  }
  for (const KeypointFrame& frame : people) {
    for (const DetectedPerson& p : frame.people) found.push_back(&p);
  }
  const bool normalized = ResolveCoordinates(reading.coordinates, found) == Coordinates::kNormalized;
  DetectionFrames out;
  for (size_t i = 0; i < people.size(); ++i) {
    KeypointFrame& frame = people[i];
    frame.frame_number = static_cast<int>(i);  // the request's own numbering
    for (DetectedPerson& person : frame.people) {
      if (normalized) NormalizedToPixels(reading.camera.width, reading.camera.height, &person);
    }
    out.selected.push_back(SelectMainPerson(frame));
  }
  const auto name = [&](size_t frame, size_t person) {
    return FrameWhere(frame, frames.size()) + (several[frame] ? " person " + std::to_string(person) : "");
  };
  Result<PeopleFrames> mapped = MapPeopleJob{people, reading.camera, reading.threshold, "request", name}.Run();
  if (!mapped.ok()) return mapped.status();
  static_cast<PeopleFrames&>(out) = std::move(*mapped);
  return out;
}

ParsedFrames SelectedPeople(const DetectionFrames& frames) {
  ParsedFrames out;
  out.source.reserve(frames.frames());
  for (int f = 0; f < frames.frames(); ++f) {
    const int main = frames.selected[f];
    if (main < 0) {
      out.source.push_back(-1);
      continue;
    }
    out.source.push_back(static_cast<int>(out.points.size()));
    out.points.push_back(frames.points[f][main]);
  }
  return out;
}

Result<ParsedFrames> ParseFrames(const std::vector<const json*>& frames, const FrameReading& reading) {
  Result<DetectionFrames> detections = ParseDetections(frames, reading);
  if (!detections.ok()) return detections.status();
  return SelectedPeople(*detections);
}

const char* PeopleModeName(PeopleMode mode) { return mode == PeopleMode::kAll ? "all" : "main"; }

Result<PeopleMode> PeopleField(const json& request) {
  const json* value = FindField(request, "people");
  if (!value) return PeopleMode::kMain;
  if (value->is_string() && value->get<std::string>() == "main") return PeopleMode::kMain;
  if (value->is_string() && value->get<std::string>() == "all") return PeopleMode::kAll;
  return Status::InvalidArgument("\"people\" is " + DescribeJsonValue(*value) +
                                 ", expected \"main\" (the main performer) or \"all\" (every tracked person)");
}

Result<int> PersonIdValue(const json& value, const std::string& name) {
  const std::string expected = ", expected a person id: a whole number in [0, " + std::to_string(kMaxPersonId) + "]";
  if (value.is_number_integer()) {
    const bool negative = value.is_number_unsigned() ? false : value.get<std::int64_t>() < 0;
    if (negative || value.get<std::uint64_t>() > static_cast<std::uint64_t>(kMaxPersonId)) {
      return Status::InvalidArgument(name + " " + value.dump() + " is out of range" + expected);
    }
    return static_cast<int>(value.get<std::int64_t>());
  }
  if (value.is_string()) {
    const std::string text = value.get<std::string>();
    if (text.empty() || text.size() > 10 || text.find_first_not_of("0123456789") != std::string::npos) {
      return Status::InvalidArgument(name + " '" + text.substr(0, 32) + "' is not a person id" + expected);
    }
    const long long v = std::stoll(text);
    if (v > kMaxPersonId) return Status::InvalidArgument(name + " " + text + " is out of range" + expected);
    return static_cast<int>(v);
  }
  return Status::InvalidArgument(name + " is " + DescribeJsonValue(value) + expected);
}

}  // namespace mocapnet::server
