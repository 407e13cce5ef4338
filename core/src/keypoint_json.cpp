#include "mocapnet/keypoint_io.h"
#include "mocapnet/keypoint_json.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cfloat>
#include <climits>
#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <system_error>
#include <utility>

namespace mocapnet {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

constexpr std::string_view kKeypointsSuffix = "_keypoints.json";
constexpr size_t kHandValues = 3 * keypoints::kOpenPoseHandPoints;

// ---------------------------------------------------------------------------
// Small string helpers.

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

// A field as quoted in a message: bounded, so a corrupt file cannot produce
// a huge message.
std::string Quote(std::string_view field) {
  constexpr size_t kMax = 32;
  if (field.size() > kMax) return "\"" + std::string(field.substr(0, kMax)) + "...\"";
  return "\"" + std::string(field) + "\"";
}

// "an array", "a string": a JSON value's type for messages.
std::string TypeName(const json& value) {
  const std::string name = value.type_name();
  return (name == "array" || name == "object" ? "an " : "a ") + name;
}

std::string FileName(const std::string& path) { return fs::path(path).filename().string(); }

// Like ReadWholeFile (bvh.h), but tells a missing file and a directory apart.
Result<std::string> ReadInputFile(const std::string& path) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) return Status::NotFound(path + ": no such file");
  if (fs::is_directory(status)) return Status::InvalidArgument(path + ": is a directory, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::IoError(path + ": cannot open for reading");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return Status::IoError(path + ": read failed");
  return text;
}

// ---------------------------------------------------------------------------
// OpenPose file names.

struct NameFrame {
  bool has_number = false;  // the name has digits before "_keypoints.json"
  bool fits = true;         // ... and they fit an int
  int number = 0;
};

bool IsKeypointsFileName(std::string_view name) {
  return name.size() > kKeypointsSuffix.size() && name.ends_with(kKeypointsSuffix);
}

// The frame number of "<name>_<digits>_keypoints.json": the last run of
// digits before "_keypoints". Parsed by hand because OpenPose pads to 12
// digits, and a run of any length must not overflow.
NameFrame FrameNumberInName(std::string_view name) {
  NameFrame out;
  if (!IsKeypointsFileName(name)) return out;
  const std::string_view stem = name.substr(0, name.size() - kKeypointsSuffix.size());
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

// ---------------------------------------------------------------------------
// OpenPose JSON.

// Finds where a malformed document fails: json::parse with exceptions off
// only says that it failed, the SAX interface also says where.
class ErrorLocator : public nlohmann::json_sax<json> {
 public:
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return true; }
  bool key(string_t&) override { return true; }
  bool end_object() override { return true; }
  bool start_array(std::size_t) override { return true; }
  bool end_array() override { return true; }
  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& ex) override {
    position_ = position;
    description_ = ex.what();
    // Drop the "[json.exception.parse_error.101] " prefix.
    const size_t bracket = description_.find("] ");
    if (description_.starts_with("[") && bracket != std::string::npos) description_.erase(0, bracket + 2);
    // The description quotes the last token read, which may be a long string.
    constexpr size_t kMaxDescription = 240;
    if (description_.size() > kMaxDescription) description_ = description_.substr(0, kMaxDescription) + "...";
    return false;  // stop; never throw
  }

  std::optional<size_t> position_;
  std::string description_;
};

Status NumberAsFloat(const json& value, const std::string& at, float* out) {
  if (!value.is_number()) return Status::InvalidArgument(at + " is " + TypeName(value) + ", expected a number");
  // Checked as a double: converting an out-of-range double to float is
  // undefined behaviour.
  const double d = value.get<double>();
  if (!(std::fabs(d) <= FLT_MAX)) return Status::InvalidArgument(at + " " + value.dump() + " does not fit a float");
  *out = static_cast<float>(d);
  return Status::Ok();
}

// Reads `person[field]` as a flat array of finite numbers whose every third
// value (a confidence) lies in [0, 1]. A missing field reads as empty when
// `required` is false.
Status ReadTriplets(const json& person, const char* field, bool required, const std::string& where,
                    std::vector<float>* out) {
  out->clear();
  const auto it = person.find(field);
  if (it == person.end()) {
    if (required) return Status::InvalidArgument(where + ": no \"" + field + "\" array");
    return Status::Ok();
  }
  if (!it->is_array()) {
    return Status::InvalidArgument(where + " " + field + ": is " + TypeName(*it) + ", expected an array");
  }
  out->reserve(it->size());
  for (size_t i = 0; i < it->size(); ++i) {
    const json& value = (*it)[i];
    const std::string at = where + " " + field + "[" + std::to_string(i) + "]";
    float f = 0;
    MOCAPNET_RETURN_IF_ERROR(NumberAsFloat(value, at, &f));
    if (i % 3 == 2 && (f < 0.0f || f > 1.0f)) {
      return Status::InvalidArgument(at + " is a confidence of " + value.dump() + ", expected [0, 1]");
    }
    out->push_back(f);
  }
  return Status::Ok();
}

// OpenPose writes "person_id": [-1] without tracking and [id] with it; a
// bare number is accepted too. Missing or -1: no identity.
Status ReadPersonId(const json& person, const std::string& where, int* id) {
  *id = -1;
  const auto it = person.find("person_id");
  if (it == person.end()) return Status::Ok();
  const json* value = &*it;
  if (value->is_array()) {
    if (value->empty()) return Status::Ok();
    if (value->size() != 1) {
      return Status::InvalidArgument(where + " person_id: has " + std::to_string(value->size()) +
                                     " values, expected one");
    }
    value = &(*value)[0];
  }
  if (!value->is_number_integer() || value->get<std::int64_t>() < -1 ||
      value->get<std::int64_t>() > INT_MAX) {
    return Status::InvalidArgument(where + " person_id: is " + TypeName(*value) +
                                   ", expected an integer >= -1 (-1: no identity)");
  }
  *id = static_cast<int>(value->get<std::int64_t>());
  return Status::Ok();
}

Status ReadPerson(const json& person, const PersonFields& fields, const std::string& where, DetectedPerson* out) {
  if (!person.is_object()) {
    return Status::InvalidArgument(where + ": is " + TypeName(person) + ", expected an object");
  }
  MOCAPNET_RETURN_IF_ERROR(ReadTriplets(person, fields.body, true, where, &out->body));
  MOCAPNET_RETURN_IF_ERROR(ReadPersonId(person, where, &out->detector_id));
  if (out->body.size() % 3 != 0 || !KeypointFormatForPoints(static_cast<int>(out->body.size() / 3), &out->format)) {
    return Status::InvalidArgument(where + " " + fields.body + ": has " + std::to_string(out->body.size()) +
                                   " values, expected " + KeypointFormatSizes(3));
  }
  const std::pair<const char*, std::vector<float>*> hands[] = {{fields.left_hand, &out->left_hand},
                                                               {fields.right_hand, &out->right_hand}};
  for (const auto& [field, values] : hands) {
    MOCAPNET_RETURN_IF_ERROR(ReadTriplets(person, field, false, where, values));
    if (!values->empty() && values->size() != kHandValues) {
      return Status::InvalidArgument(where + " " + field + ": has " + std::to_string(values->size()) +
                                     " values, expected 0 or 63 (21 hand points x 3)");
    }
    if (!values->empty() && KeypointFormatHasHands(out->format)) {
      return Status::InvalidArgument(where + " " + field + ": must be empty when " + fields.body + " holds the " +
                                     std::string(KeypointFormatName(out->format)) +
                                     " points, which include the hands");
    }
  }
  return Status::Ok();
}

Result<KeypointFrame> ReadOpenPoseDocument(const json& doc, const std::string& source) {
  if (!doc.is_object()) {
    return Status::InvalidArgument(source + ": top level is " + TypeName(doc) +
                                   ", expected an object with a \"people\" array");
  }
  const auto people = doc.find("people");
  if (people == doc.end()) return Status::InvalidArgument(source + ": no \"people\" array");
  if (!people->is_array()) {
    return Status::InvalidArgument(source + ": \"people\" is " + TypeName(*people) +
                                   ", expected an array");
  }
  KeypointFrame frame;
  frame.people.resize(people->size());
  for (size_t k = 0; k < people->size(); ++k) {
    MOCAPNET_RETURN_IF_ERROR(ReadPerson((*people)[k], kOpenPoseFields, source + " person " + std::to_string(k),
                                        &frame.people[k]));
  }
  return frame;
}

Result<KeypointFrame> ParseOpenPoseJsonUnguarded(std::string_view text, const std::string& source) {
  const NameFrame name = FrameNumberInName(FileName(source));
  if (!name.fits) return Status::InvalidArgument(source + ": frame number in the file name does not fit an int");
  Result<json> doc = ParseJson(text, source);
  if (!doc.ok()) return doc.status();
  Result<KeypointFrame> frame = ReadOpenPoseDocument(*doc, source);
  if (frame.ok()) frame->frame_number = name.number;
  return frame;
}

// ---------------------------------------------------------------------------
// MMPose inferencer predictions.

const json* FindArray(const json& object, const char* field, const std::string& where, Status* error) {
  const auto it = object.find(field);
  if (it == object.end()) {
    *error = Status::InvalidArgument(where + ": no \"" + field + "\" array");
    return nullptr;
  }
  if (!it->is_array()) {
    *error = Status::InvalidArgument(where + " " + field + ": is " + TypeName(*it) + ", expected an array");
    return nullptr;
  }
  return &*it;
}

// {"keypoints": [[x, y], ...], "keypoint_scores": [s, ...], ...}; other
// fields (bbox, bbox_score) are ignored. Scores above 1 count as 1: the
// scores of SimCC heads (RTMPose) are not bounded by 1.
Status ReadMmposeInstance(const json& instance, const std::string& where, DetectedPerson* out) {
  if (!instance.is_object()) {
    return Status::InvalidArgument(where + ": is " + TypeName(instance) + ", expected an object");
  }
  Status error;
  const json* points = FindArray(instance, "keypoints", where, &error);
  if (!points) return error;
  const json* scores = FindArray(instance, "keypoint_scores", where, &error);
  if (!scores) return error;
  if (scores->size() != points->size()) {
    return Status::InvalidArgument(where + ": " + std::to_string(scores->size()) + " keypoint_scores for " +
                                   std::to_string(points->size()) + " keypoints, expected one score per keypoint");
  }
  if (!KeypointFormatForPoints(static_cast<int>(points->size()), &out->format)) {
    return Status::InvalidArgument(where + " keypoints: has " + std::to_string(points->size()) +
                                   " points, expected " + KeypointFormatSizes(1));
  }
  out->body.assign(3 * points->size(), 0.0f);
  for (size_t i = 0; i < points->size(); ++i) {
    const json& point = (*points)[i];
    const std::string at = where + " keypoints[" + std::to_string(i) + "]";
    if (!point.is_array() || point.size() != 2) {
      return Status::InvalidArgument(at + " is " + DescribeJsonValue(point) + ", expected [x, y]");
    }
    MOCAPNET_RETURN_IF_ERROR(NumberAsFloat(point[0], at + "[0]", &out->body[3 * i]));
    MOCAPNET_RETURN_IF_ERROR(NumberAsFloat(point[1], at + "[1]", &out->body[3 * i + 1]));
    float score = 0;
    const std::string score_at = where + " keypoint_scores[" + std::to_string(i) + "]";
    MOCAPNET_RETURN_IF_ERROR(NumberAsFloat((*scores)[i], score_at, &score));
    if (!(score >= 0.0f)) return Status::InvalidArgument(score_at + " is " + (*scores)[i].dump() + ", expected >= 0");
    out->body[3 * i + 2] = std::min(score, 1.0f);
  }
  return Status::Ok();
}

Status ReadMmposeInstances(const json& instances, const std::string& where, KeypointFrame* frame) {
  frame->people.resize(instances.size());
  for (size_t k = 0; k < instances.size(); ++k) {
    MOCAPNET_RETURN_IF_ERROR(
        ReadMmposeInstance(instances[k], where + " instance " + std::to_string(k), &frame->people[k]));
  }
  return Status::Ok();
}

// A video's file: [{"frame_id": 0, "instances": [...]}, ...]; an image's
// file: the list of its instances ([] is a frame without a person).
Result<std::vector<KeypointFrame>> ReadMmposeDocument(const json& doc, const std::string& source) {
  const bool video = !doc.empty() && doc[0].is_object() && doc[0].contains("instances");
  if (!video) {
    std::vector<KeypointFrame> frames(1);
    MOCAPNET_RETURN_IF_ERROR(ReadMmposeInstances(doc, source, &frames[0]));
    return frames;
  }
  std::vector<KeypointFrame> frames(doc.size());
  for (size_t f = 0; f < doc.size(); ++f) {
    const std::string where = source + " frame " + std::to_string(f);
    if (!doc[f].is_object()) return Status::InvalidArgument(where + ": is " + TypeName(doc[f]) + ", expected an object");
    Status error;
    const json* instances = FindArray(doc[f], "instances", where, &error);
    if (!instances) return error;
    frames[f].frame_number = static_cast<int>(f);
    if (const auto id = doc[f].find("frame_id"); id != doc[f].end()) {
      if (!id->is_number_integer() || id->get<long long>() < 0 || id->get<long long>() > INT_MAX) {
        return Status::InvalidArgument(where + " frame_id: is " + DescribeJsonValue(*id) +
                                       ", expected a non-negative integer");
      }
      frames[f].frame_number = id->get<int>();
    }
    MOCAPNET_RETURN_IF_ERROR(ReadMmposeInstances(*instances, where, &frames[f]));
  }
  return frames;
}

// One .json file: an OpenPose document (an object) or MMPose predictions (a list).
Result<std::vector<KeypointFrame>> ParseKeypointJsonUnguarded(std::string_view text, const std::string& source) {
  Result<json> doc = ParseJson(text, source);
  if (!doc.ok()) return doc.status();
  if (doc->is_array()) return ReadMmposeDocument(*doc, source);
  Result<KeypointFrame> frame = ParseOpenPoseJsonUnguarded(text, source);
  if (!frame.ok()) return frame.status();
  return std::vector<KeypointFrame>{std::move(frame).value()};
}

// ---------------------------------------------------------------------------
// MocapNET CSV.

// BODY25 points as MocapNET names them. MocapNET itself calls the left
// wrist "lhand" (as the right one "rhand"); "lwrist" is accepted first.
struct CsvBodyName {
  std::string_view name;
  std::string_view alias;  // empty: none
};
constexpr CsvBodyName kCsvBodyNames[keypoints::kBodyPoints] = {
    {"head", ""}, {"neck", ""}, {"rshoulder", ""}, {"relbow", ""}, {"rhand", ""}, {"lshoulder", ""},
    {"lelbow", ""}, {"lwrist", "lhand"}, {"hip", ""}, {"rhip", ""}, {"rknee", ""}, {"rfoot", ""},
    {"lhip", ""}, {"lknee", ""}, {"lfoot", ""}, {"endsite_eye.r", ""}, {"endsite_eye.l", ""},
    {"rear", ""}, {"lear", ""}, {"endsite_toe1-2.l", ""}, {"endsite_toe5-3.l", ""}, {"lheel", ""},
    {"endsite_toe1-2.r", ""}, {"endsite_toe5-3.r", ""}, {"rheel", ""}};

// OpenPose hand order; the side suffix and wrist/thumb prefixes are added.
constexpr std::string_view kCsvFingerNames[keypoints::kOpenPoseHandPoints - 2] = {
    "finger1-2", "finger1-3", "endsite_finger1-3", "finger2-1", "finger2-2", "finger2-3", "endsite_finger2-3",
    "finger3-1", "finger3-2", "finger3-3", "endsite_finger3-3", "finger4-1", "finger4-2", "finger4-3",
    "endsite_finger4-3", "finger5-1", "finger5-2", "finger5-3", "endsite_finger5-3"};

std::string CsvHandName(char side, int point) {
  if (point == 0) return std::string(1, side) + "hand";
  if (point == 1) return std::string(1, side) + "thumb";
  return std::string(kCsvFingerNames[point - 2]) + "." + side;
}

// MocapNET 2 and later: 2D_X_<joint>,2D_Y_<joint>,2D_vis_<joint> over the
// joints of MocapNET's BVH armature (its MocapNETInputUncompressedJointNames,
// src/MocapNETLib/mocapnet.hpp in FORTH-ModelBasedTracker/MocapNET), read as
// the internal format. Joints with no internal point (abdomen, chest, the
// eyes' end sites, collars, buttocks) are ignored. MocapNET's converters
// write OpenPose's nose into "head" (as in the older CSV above), its ankles
// into "rfoot"/"lfoot" and its big toes into the feet's end sites.
struct MocapNetJoint {
  std::string_view name;
  int point;
};
constexpr MocapNetJoint kMocapNetJointNames[] = {
    {"hip", keypoints::kMidHip}, {"neck", keypoints::kNeck}, {"head", keypoints::kNose},
    {"lefteye", keypoints::kLEye}, {"righteye", keypoints::kREye},
    {"rshoulder", keypoints::kRShoulder}, {"relbow", keypoints::kRElbow}, {"rhand", keypoints::kRWrist},
    {"lshoulder", keypoints::kLShoulder}, {"lelbow", keypoints::kLElbow}, {"lhand", keypoints::kLWrist},
    {"rhip", keypoints::kRHip}, {"rknee", keypoints::kRKnee}, {"rfoot", keypoints::kRAnkle},
    {"es_rfoot", keypoints::kRBigToe}, {"lhip", keypoints::kLHip}, {"lknee", keypoints::kLKnee},
    {"lfoot", keypoints::kLAnkle}, {"es_lfoot", keypoints::kLBigToe}};
// Hand joints after the side letter, in internal hand order (wrist first).
constexpr std::string_view kMocapNetHandJoints[keypoints::kHandPoints] = {
    "hand",  "thumb1", "thumb2", "es_thumb2", "index1", "index2", "es_index2", "mid1",
    "mid2",  "es_mid2", "ring1", "ring2", "es_ring2", "pinky1", "pinky2", "es_pinky2"};

std::string MocapNetHandJoint(char side, int h) {
  const std::string_view joint = kMocapNetHandJoints[h];
  if (joint.starts_with("es_")) return "es_" + std::string(1, side) + std::string(joint.substr(3));
  return std::string(1, side) + std::string(joint);
}

struct CsvTriplet {
  int x = -1, y = -1, v = -1;  // column indices
  bool present() const { return x >= 0 && y >= 0 && v >= 0; }
};

struct CsvLayout {
  std::vector<std::string> names;  // trimmed header names, for messages
  int frame = -1;
  int skeleton = -1;
  // MocapNET 2 names (2D_X_...): the rows are internal-format people.
  bool internal = false;
  std::array<CsvTriplet, keypoints::kPointCount> points;
  std::array<CsvTriplet, keypoints::kBodyPoints> body;
  std::array<std::array<CsvTriplet, keypoints::kOpenPoseHandPoints>, 2> hands;  // left, right
  std::array<bool, 2> has_hand{};
};

struct CsvLine {
  int number;  // 1-based, as an editor shows it
  std::string_view text;
};

// Splits on '\n', drops a '\r' before it (CRLF files), a UTF-8 byte order
// mark, and blank lines.
std::vector<CsvLine> SplitLines(std::string_view text) {
  if (text.starts_with("\xEF\xBB\xBF")) text.remove_prefix(3);
  std::vector<CsvLine> lines;
  int number = 0;
  while (!text.empty()) {
    const size_t end = text.find('\n');
    std::string_view line = text.substr(0, end);
    text = end == std::string_view::npos ? std::string_view() : text.substr(end + 1);
    ++number;
    if (line.ends_with('\r')) line.remove_suffix(1);
    if (!Trim(line).empty()) lines.push_back({number, line});
  }
  return lines;
}

// Fields of one line. One trailing empty field is dropped: MocapNET ends
// some header rows with a comma, and rows may or may not do the same.
std::vector<std::string_view> SplitFields(std::string_view line) {
  std::vector<std::string_view> fields;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    fields.push_back(Trim(line.substr(start, comma == std::string_view::npos ? comma : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  if (fields.size() > 1 && fields.back().empty()) fields.pop_back();
  return fields;
}

// The MocapNET 2 header: joints found by name; a hand whose finger columns
// are all missing is left out (its wrist too, as in the older CSV).
template <class Find>
Result<CsvLayout> ReadMocapNet2Header(const CsvLine& header, const std::string& source, const Find& find,
                                      CsvLayout layout) {
  auto triplet = [&](std::string_view joint) {
    const std::string j(joint);
    return CsvTriplet{find("2D_X_" + j), find("2D_Y_" + j), find("2D_vis_" + j)};
  };
  bool any_body = false;
  for (const MocapNetJoint& joint : kMocapNetJointNames) {
    layout.points[joint.point] = triplet(joint.name);
    any_body = any_body || layout.points[joint.point].present();
  }
  if (!any_body) {
    return Status::InvalidArgument(source + " line " + std::to_string(header.number) +
                                   ": no body columns in the header (expected 2D_X_<joint>,2D_Y_<joint>,"
                                   "2D_vis_<joint> triplets such as 2D_X_hip,2D_Y_hip,2D_vis_hip)");
  }
  for (const auto& [side, first] : {std::pair{'l', keypoints::kLeftHandFirst}, std::pair{'r', keypoints::kRightHandFirst}}) {
    bool fingers = false;
    for (int h = 1; h < keypoints::kHandPoints; ++h) {
      layout.points[first + h] = triplet(MocapNetHandJoint(side, h));
      fingers = fingers || layout.points[first + h].present();
    }
    if (fingers) layout.points[first] = triplet(MocapNetHandJoint(side, 0));
  }
  return layout;
}

Result<CsvLayout> ReadCsvHeader(const CsvLine& header, const std::string& source) {
  CsvLayout layout;
  // Lower-cased name -> first column with it. Matching ignores case because
  // MocapNET's own files spell e.g. "2DX_EndSite_eye.l" and "2dx_endsite_eye.l".
  std::map<std::string, int> columns;
  for (std::string_view field : SplitFields(header.text)) {
    layout.names.emplace_back(field);
    columns.emplace(Lower(field), static_cast<int>(layout.names.size()) - 1);
  }
  auto find = [&](const std::string& name) {
    const auto it = columns.find(Lower(name));
    return it == columns.end() ? -1 : it->second;
  };
  auto triplet = [&](std::string_view point) {
    const std::string p(point);
    return CsvTriplet{find("2DX_" + p), find("2DY_" + p), find("visible_" + p)};
  };
  layout.frame = find("frameNumber");
  layout.skeleton = find("skeletonID");
  layout.internal = std::any_of(layout.names.begin(), layout.names.end(),
                                [](const std::string& n) { return Lower(n).starts_with("2d_x_"); });
  if (layout.internal) return ReadMocapNet2Header(header, source, find, std::move(layout));
  bool any_body = false;
  for (int i = 0; i < keypoints::kBodyPoints; ++i) {
    layout.body[i] = triplet(kCsvBodyNames[i].name);
    if (!layout.body[i].present() && !kCsvBodyNames[i].alias.empty()) {
      layout.body[i] = triplet(kCsvBodyNames[i].alias);
    }
    any_body = any_body || layout.body[i].present();
  }
  if (!any_body) {
    return Status::InvalidArgument(source + " line " + std::to_string(header.number) +
                                   ": no body columns in the header (expected 2DX_<name>,2DY_<name>,"
                                   "visible_<name> triplets such as 2DX_head,2DY_head,visible_head)");
  }
  for (int side = 0; side < 2; ++side) {
    for (int p = 0; p < keypoints::kOpenPoseHandPoints; ++p) {
      layout.hands[side][p] = triplet(CsvHandName(side == 0 ? 'l' : 'r', p));
      // The wrist columns ("lhand", "rhand") are body columns too, so only
      // the other 20 points tell that the file has hands.
      if (p > 0) layout.has_hand[side] = layout.has_hand[side] || layout.hands[side][p].present();
    }
  }
  return layout;
}

// One CSV row, with coordinates as written (normalized or pixels).
struct CsvRow {
  int line = 0;
  int frame = 0;
  int skeleton = 0;
  DetectedPerson person;
};

class CsvRowReader {
 public:
  CsvRowReader(const CsvLayout& layout, const std::string& source) : layout_(layout), source_(source) {}

  // Reads the row on `line`; `index` is its position among the data rows.
  Status Read(const CsvLine& line, int index, CsvRow* row) {
    fields_ = SplitFields(line.text);
    line_ = line.number;
    if (fields_.size() != layout_.names.size()) {
      return Status::InvalidArgument(Where() + ": has " + std::to_string(fields_.size()) + " fields, expected " +
                                     std::to_string(layout_.names.size()) + " as in the header");
    }
    row->line = line.number;
    row->frame = index;
    if (layout_.frame >= 0) MOCAPNET_RETURN_IF_ERROR(Index(layout_.frame, &row->frame));
    if (layout_.skeleton >= 0) MOCAPNET_RETURN_IF_ERROR(Index(layout_.skeleton, &row->skeleton));
    row->person.detector_id = layout_.skeleton >= 0 ? row->skeleton : -1;
    if (layout_.internal) {
      row->person.format = KeypointFormat::kInternal;
      return Points(layout_.points.data(), keypoints::kPointCount, &row->person.body);
    }
    row->person.format = KeypointFormat::kBody25;
    MOCAPNET_RETURN_IF_ERROR(Points(layout_.body.data(), keypoints::kBodyPoints, &row->person.body));
    if (layout_.has_hand[0]) {
      MOCAPNET_RETURN_IF_ERROR(
          Points(layout_.hands[0].data(), keypoints::kOpenPoseHandPoints, &row->person.left_hand));
    }
    if (layout_.has_hand[1]) {
      MOCAPNET_RETURN_IF_ERROR(
          Points(layout_.hands[1].data(), keypoints::kOpenPoseHandPoints, &row->person.right_hand));
    }
    return Status::Ok();
  }

 private:
  std::string Where() const { return source_ + " line " + std::to_string(line_); }
  std::string Where(int column) const { return Where() + " column " + layout_.names[column]; }

  Status Number(int column, double* value) const {
    std::string_view field = fields_[column];
    if (field.empty()) return Status::InvalidArgument(Where(column) + ": is empty, expected a number");
    if (field.front() == '+') field.remove_prefix(1);
    const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), *value);
    if (ec != std::errc() || end != field.data() + field.size()) {
      return Status::InvalidArgument(Where(column) + ": " + Quote(fields_[column]) + " is not a number");
    }
    if (!std::isfinite(*value)) {
      return Status::InvalidArgument(Where(column) + ": " + Quote(fields_[column]) + ", expected a finite number");
    }
    // Values are stored as floats; converting an out-of-range double to
    // float is undefined behaviour.
    if (std::fabs(*value) > FLT_MAX) {
      return Status::InvalidArgument(Where(column) + ": " + Quote(fields_[column]) + " does not fit a float");
    }
    return Status::Ok();
  }

  Status Index(int column, int* value) const {
    double number = 0;
    MOCAPNET_RETURN_IF_ERROR(Number(column, &number));
    if (number < 0 || number > INT_MAX || number != std::floor(number)) {
      return Status::InvalidArgument(Where(column) + ": " + Quote(fields_[column]) +
                                     ", expected a non-negative integer");
    }
    *value = static_cast<int>(number);
    return Status::Ok();
  }

  // Appends (x, y, visibility) for `count` points; a point without its
  // three columns is (0, 0, 0), never visible.
  Status Points(const CsvTriplet* triplets, int count, std::vector<float>* out) {
    out->assign(3 * static_cast<size_t>(count), 0.0f);
    for (int p = 0; p < count; ++p) {
      const CsvTriplet& t = triplets[p];
      if (!t.present()) continue;
      double x = 0, y = 0, v = 0;
      MOCAPNET_RETURN_IF_ERROR(Number(t.x, &x));
      MOCAPNET_RETURN_IF_ERROR(Number(t.y, &y));
      MOCAPNET_RETURN_IF_ERROR(Number(t.v, &v));
      if (v < 0 || v > 1) {
        return Status::InvalidArgument(Where(t.v) + ": " + Quote(fields_[t.v]) + ", expected a visibility in [0, 1]");
      }
      (*out)[3 * p] = static_cast<float>(x);
      (*out)[3 * p + 1] = static_cast<float>(y);
      (*out)[3 * p + 2] = static_cast<float>(v);
    }
    return Status::Ok();
  }

  const CsvLayout& layout_;
  const std::string& source_;
  std::vector<std::string_view> fields_;
  int line_ = 0;
};

// Groups rows into frames ordered by frame number, people by skeleton ID.
Result<std::vector<KeypointFrame>> GroupRows(std::vector<CsvRow> rows, const std::string& source) {
  std::stable_sort(rows.begin(), rows.end(), [](const CsvRow& a, const CsvRow& b) {
    return a.frame != b.frame ? a.frame < b.frame : a.skeleton < b.skeleton;
  });
  std::vector<KeypointFrame> frames;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (i > 0 && rows[i].frame == rows[i - 1].frame && rows[i].skeleton == rows[i - 1].skeleton) {
      return Status::InvalidArgument(source + " lines " + std::to_string(rows[i - 1].line) + " and " +
                                     std::to_string(rows[i].line) + ": both hold frame " +
                                     std::to_string(rows[i].frame) + " skeleton " +
                                     std::to_string(rows[i].skeleton) + ", expected one row per frame and skeleton");
    }
    if (frames.empty() || frames.back().frame_number != rows[i].frame) {
      frames.emplace_back();
      frames.back().frame_number = rows[i].frame;
    }
    frames.back().people.push_back(std::move(rows[i].person));
  }
  return frames;
}

Status CheckFrameSize(const ReadOptions& options, const std::string& source) {
  if (options.width <= 0 || options.height <= 0) {
    return Status::InvalidArgument(source + ": frame size must be positive to scale normalized coordinates, got " +
                                   std::to_string(options.width) + " x " + std::to_string(options.height));
  }
  return Status::Ok();
}

// The rows as written (normalized or pixels), grouped into frames.
Result<std::vector<KeypointFrame>> ParseMocapNetCsvAsWritten(std::string_view text, const std::string& source) {
  const std::vector<CsvLine> lines = SplitLines(text);
  if (lines.empty()) return Status::InvalidArgument(source + ": empty file, expected a header row");
  Result<CsvLayout> layout = ReadCsvHeader(lines[0], source);
  if (!layout.ok()) return layout.status();

  CsvRowReader reader(*layout, source);
  std::vector<CsvRow> rows(lines.size() - 1);
  for (size_t i = 1; i < lines.size(); ++i) {
    MOCAPNET_RETURN_IF_ERROR(reader.Read(lines[i], static_cast<int>(i - 1), &rows[i - 1]));
  }
  return GroupRows(std::move(rows), source);
}

// Appends the shortest decimal form that reads back as the same float.
void AppendFloat(float value, std::string* out) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out->append(buffer, result.ptr);
}

// JSON has no NaN or infinity: such a triplet is written as not found.
void AppendTriplets(const std::vector<float>& values, std::string* out) {
  out->push_back('[');
  for (size_t k = 0; k < values.size(); ++k) {
    if (k > 0) out->push_back(',');
    const size_t first = k - k % 3;
    const size_t last = std::min(first + 3, values.size());
    const bool finite = std::all_of(values.begin() + first, values.begin() + last,
                                    [](float v) { return std::isfinite(v); });
    AppendFloat(finite ? values[k] : 0.0f, out);
  }
  out->push_back(']');
}

}  // namespace

// The byte offset is nlohmann's count of bytes read when the error was
// found, i.e. the 1-based position of the offending byte.
Status MalformedJson(std::string_view text, const std::string& source) {
  ErrorLocator locator;
  json::sax_parse(text.begin(), text.end(), &locator);
  if (!locator.position_) return Status::InvalidArgument(source + ": malformed JSON");
  return Status::InvalidArgument(source + ": malformed JSON at byte " + std::to_string(*locator.position_) +
                                 ": " + locator.description_);
}

Result<json> ParseJson(std::string_view text, const std::string& source) { return ParseJson(text, source, {}); }

size_t JsonValueBytes(json::parse_event_t event, const json& parsed) {
  constexpr size_t kValue = sizeof(json), kHeap = 16;  // malloc's overhead per block
  switch (event) {
    case json::parse_event_t::object_start: return kValue + sizeof(json::object_t) + kHeap;
    case json::parse_event_t::array_start: return kValue + sizeof(json::array_t) + kHeap;
    case json::parse_event_t::key: {
      const size_t key = parsed.get_ref<const std::string&>().size();
      return 32 + sizeof(std::string) + kHeap + (key > 15 ? key + 1 + kHeap : 0);  // map node and key
    }
    case json::parse_event_t::value:
      if (!parsed.is_string()) return kValue;
      return kValue + sizeof(std::string) + kHeap + [&] {
        const size_t n = parsed.get_ref<const std::string&>().size();
        return n > 15 ? n + 1 + kHeap : 0;
      }();
    default: return 0;
  }
}

namespace {

// The memory a parsed document holds at its peak: the values kept
// (JsonValueBytes) plus two more copies of the largest array at each depth.
// A growing vector moves its elements into a new buffer while the old one is
// still held, and nlohmann destroys a value by moving its children onto a
// stack of its own, a vector that grows the same way while the array still
// holds them (json.hpp, json_value::destroy). Counting the values alone let
// a 1 MiB array of numbers (12 x allowed) peak at 18 x its size when refused.
class ParseMemory {
 public:
  // The estimate after `event` (nlohmann's callback argument).
  size_t Add(json::parse_event_t event, const json& parsed) {
    using E = json::parse_event_t;
    const bool element = event == E::value || event == E::array_start || event == E::object_start;
    if (element && depth_ > 0 && open_is_array_[depth_ - 1]) {
      size_t& largest = largest_array_[depth_ - 1];
      if (++elements_[depth_ - 1] > largest) largest = elements_[depth_ - 1], ++copy_elements_;
    }
    if ((event == E::array_start || event == E::object_start) && depth_ < kDepths) {
      open_is_array_[depth_] = event == E::array_start;
      elements_[depth_++] = 0;
    }
    if ((event == E::array_end || event == E::object_end) && depth_ > 0) --depth_;
    values_ += JsonValueBytes(event, parsed);
    return values_ + copy_elements_ * 2 * sizeof(json);
  }

 private:
  static constexpr size_t kDepths = kMaxJsonDepth + 1;  // ParseJson stops one level deeper
  size_t depth_ = 0;
  std::array<bool, kDepths> open_is_array_{};
  std::array<size_t, kDepths> elements_{};       // of the open container at each depth
  std::array<size_t, kDepths> largest_array_{};  // the most elements an array at each depth had
  size_t copy_elements_ = 0;                     // the sum of largest_array_
  size_t values_ = 0;
};

}  // namespace

Result<json> ParseJson(std::string_view text, const std::string& source, const JsonLimits& limits, JsonLimit* passed) {
  bool too_deep = false;
  JsonLimit limit = JsonLimit::kNone;
  ParseMemory memory;
  size_t counted = 0;
  bool in_counted = false;  // the last key at depth 1 was counted_field
  // `depth` is the number of arrays and objects around the event, so a
  // container starting at depth kMaxJsonDepth is one level too many.
  // Once a limit is passed the parse stops at once (StopParse): returning
  // false for every later value would make nlohmann search the enclosing
  // array for each discarded element, quadratic in the values kept.
  struct StopParse {};
  const json::parser_callback_t keep = [&](int depth, json::parse_event_t event, json& parsed) {
    if (too_deep || limit != JsonLimit::kNone) throw StopParse{};
    const bool opens = event == json::parse_event_t::array_start || event == json::parse_event_t::object_start;
    if (opens && depth >= kMaxJsonDepth) too_deep = true;
    if (limits.max_bytes > 0 && memory.Add(event, parsed) > limits.max_bytes) limit = JsonLimit::kBytes;
    if (limits.counted_field && depth == 1 && event == json::parse_event_t::key) {
      in_counted = parsed.get_ref<const std::string&>() == limits.counted_field;
    }
    // An element of the counted array starts at depth 2 (a scalar is a value event there).
    const bool element = depth == 2 && (opens || event == json::parse_event_t::value);
    if (in_counted && element && ++counted > limits.max_counted) limit = JsonLimit::kCounted;
    return !too_deep && limit == JsonLimit::kNone;
  };
  json doc;
  try {
    doc = json::parse(text.begin(), text.end(), keep, /*allow_exceptions=*/false);
  } catch (const StopParse&) {
  }
  if (passed) *passed = limit;
  if (too_deep) {
    return Status::InvalidArgument(source + ": JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
  }
  if (limit == JsonLimit::kCounted) {
    return Status::ResourceExhausted(source + ": more than " + std::to_string(limits.max_counted) + " elements in \"" +
                                     limits.counted_field + "\"");
  }
  if (limit == JsonLimit::kBytes) {
    return Status::ResourceExhausted(source + ": parsed, the document would take more than " +
                                     std::to_string(limits.max_bytes) + " bytes of memory");
  }
  if (doc.is_discarded()) return MalformedJson(text, source);
  return doc;
}

std::string DescribeJsonValue(const json& value) {
  constexpr size_t kMaxChars = 40;
  if (value.is_array()) return "an array of " + std::to_string(value.size()) + " values";
  if (value.is_object()) return "an object of " + std::to_string(value.size()) + " fields";
  if (value.is_string() && value.get_ref<const std::string&>().size() > kMaxChars) {
    return json(value.get_ref<const std::string&>().substr(0, kMaxChars)).dump(-1, ' ', false,
                                                                                json::error_handler_t::replace) + "...";
  }
  return value.dump(-1, ' ', false, json::error_handler_t::replace);
}

Result<DetectedPerson> PersonFromJson(const json& person, const PersonFields& fields, const std::string& where) {
  DetectedPerson out;
  MOCAPNET_RETURN_IF_ERROR(ReadPerson(person, fields, where, &out));
  return out;
}

Result<KeypointFrame> FrameFromOpenPoseJson(const json& doc, const std::string& where) {
  return ReadOpenPoseDocument(doc, where);
}

Result<KeypointFrame> ParseOpenPoseJson(std::string_view text, const std::string& source) {
  // nlohmann::json is used without exceptions, but allocation or a library
  // corner case may still throw; nothing escapes the API.
  try {
    return ParseOpenPoseJsonUnguarded(text, source);
  } catch (const std::exception& e) {
    return Status::Internal(source + ": unexpected failure while reading OpenPose JSON: " + e.what());
  }
}

Result<KeypointFrame> ReadOpenPoseJsonFile(const std::string& path) {
  Result<std::string> text = ReadInputFile(path);
  if (!text.ok()) return text.status();
  return ParseOpenPoseJson(*text, path);
}

Result<std::vector<KeypointFrame>> ReadOpenPoseDirectory(const std::string& directory) {
  std::error_code ec;
  if (!fs::is_directory(directory, ec)) return Status::NotFound(directory + ": no such directory");
  struct Entry {
    int frame;
    std::string name;
  };
  std::vector<Entry> entries;
  fs::directory_iterator it(directory, ec);
  if (ec) return Status::IoError(directory + ": cannot list the directory: " + ec.message());
  for (; it != fs::directory_iterator(); it.increment(ec)) {
    if (ec) return Status::IoError(directory + ": cannot list the directory: " + ec.message());
    const std::string name = it->path().filename().string();
    if (!IsKeypointsFileName(name) || !it->is_regular_file(ec)) continue;
    const NameFrame frame = FrameNumberInName(name);
    if (!frame.has_number || !frame.fits) {
      return Status::InvalidArgument(directory + ": " + name +
                                     " has no frame number (expected <name>_<digits>_keypoints.json, "
                                     "with at most 2147483647)");
    }
    entries.push_back({frame.number, name});
  }
  if (ec) return Status::IoError(directory + ": cannot list the directory: " + ec.message());
  if (entries.empty()) {
    return Status::NotFound(directory + ": no OpenPose files (*_keypoints.json) in the directory");
  }
  // Numeric order: "..._10_keypoints.json" comes after "..._2_keypoints.json"
  // whatever the zero padding.
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return a.frame != b.frame ? a.frame < b.frame : a.name < b.name;
  });
  for (size_t i = 1; i < entries.size(); ++i) {
    if (entries[i].frame == entries[i - 1].frame) {
      return Status::InvalidArgument(directory + ": " + entries[i - 1].name + " and " + entries[i].name +
                                     " both hold frame " + std::to_string(entries[i].frame));
    }
  }
  std::vector<KeypointFrame> frames;
  frames.reserve(entries.size());
  for (const Entry& entry : entries) {
    Result<KeypointFrame> frame = ReadOpenPoseJsonFile((fs::path(directory) / entry.name).string());
    if (!frame.ok()) return frame.status();
    frames.push_back(std::move(frame).value());
    frames.back().frame_number = entry.frame;
  }
  return frames;
}

Coordinates ToPixels(const ReadOptions& options, std::vector<KeypointFrame>* frames) {
  std::vector<const DetectedPerson*> people;
  for (const KeypointFrame& f : *frames) {
    for (const DetectedPerson& p : f.people) people.push_back(&p);
  }
  const Coordinates used = ResolveCoordinates(options.coordinates, people);
  if (used == Coordinates::kNormalized) {
    for (KeypointFrame& f : *frames) {
      for (DetectedPerson& p : f.people) NormalizedToPixels(options.width, options.height, &p);
    }
  }
  return used;
}

namespace {

// Reads as written, then applies the coordinate rule to the whole input.
template <class Read>
Result<KeypointInput> ReadInPixels(const ReadOptions& options, const std::string& source, const Read& read) {
  MOCAPNET_RETURN_IF_ERROR(CheckFrameSize(options, source));
  try {
    Result<std::vector<KeypointFrame>> frames = read();
    if (!frames.ok()) return frames.status();
    KeypointInput input;
    input.frames = std::move(frames).value();
    input.coordinates = ToPixels(options, &input.frames);
    return input;
  } catch (const std::exception& e) {
    return Status::Internal(source + ": unexpected failure while reading: " + e.what());
  }
}

}  // namespace

Result<KeypointInput> ParseMocapNetCsv(std::string_view text, const std::string& source, const ReadOptions& options) {
  return ReadInPixels(options, source, [&] { return ParseMocapNetCsvAsWritten(text, source); });
}

Result<KeypointInput> ParseKeypointJson(std::string_view text, const std::string& source, const ReadOptions& options) {
  return ReadInPixels(options, source, [&] { return ParseKeypointJsonUnguarded(text, source); });
}

Result<KeypointInput> ReadKeypoints(const std::string& path, const ReadOptions& options) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) return Status::NotFound(path + ": no such file or directory");
  if (fs::is_directory(status)) return ReadInPixels(options, path, [&] { return ReadOpenPoseDirectory(path); });
  const std::string extension = Lower(fs::path(path).extension().string());
  if (extension != ".json" && extension != ".csv") {
    return Status::InvalidArgument(path +
                                   ": unknown keypoint input, expected a directory of OpenPose files, "
                                   "a .json file (OpenPose or MMPose) or a .csv file (MocapNET)");
  }
  Result<std::string> text = ReadInputFile(path);
  if (!text.ok()) return text.status();
  return extension == ".csv" ? ParseMocapNetCsv(*text, path, options) : ParseKeypointJson(*text, path, options);
}

std::string FormatOpenPoseJson(const std::vector<DetectedPerson>& people) {
  std::string out = "{\"version\":1.3,\"people\":[";
  for (size_t k = 0; k < people.size(); ++k) {
    if (k > 0) out.push_back(',');
    out += "{\"person_id\":[" + std::to_string(people[k].detector_id) + "],\"pose_keypoints_2d\":";
    AppendTriplets(people[k].body, &out);
    out += ",\"face_keypoints_2d\":[],\"hand_left_keypoints_2d\":";
    AppendTriplets(people[k].left_hand, &out);
    out += ",\"hand_right_keypoints_2d\":";
    AppendTriplets(people[k].right_hand, &out);
    out += ",\"pose_keypoints_3d\":[],\"face_keypoints_3d\":[],\"hand_left_keypoints_3d\":[],"
           "\"hand_right_keypoints_3d\":[]}";
  }
  out += "]}";
  return out;
}

int SelectMainPerson(const KeypointFrame& frame) {
  int best = -1;
  double best_score = -1;
  for (size_t k = 0; k < frame.people.size(); ++k) {
    const std::vector<float>& body = frame.people[k].body;
    double score = 0;
    for (size_t c = 2; c < body.size(); c += 3) {
      if (std::isfinite(body[c]) && body[c] >= keypoints::kDefaultConfidenceThreshold) score += body[c];
    }
    if (score > best_score) {  // strict: ties keep the first
      best = static_cast<int>(k);
      best_score = score;
    }
  }
  return best;
}

}  // namespace mocapnet
