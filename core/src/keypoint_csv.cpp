#include "mocapnet/keypoint_csv.h"

#include <algorithm>
#include <array>
#include <cfloat>
#include <charconv>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <utility>

#include "keypoint_read.h"

namespace mocapnet {

namespace {

using keypoint_read::Lower;
using keypoint_read::Quote;
using keypoint_read::Trim;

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
// eyes' end sites, collars, buttocks) are ignored. MocapNET's OpenPose
// converter (flattenskeletonStructureToVector in
// src/MocapNET2/MocapNETLib2/IO/jsonMocapNETHelpers.cpp) writes into "head"
// the midpoint of the ears if both were seen, else that of the eyes if both
// were seen, else the nose; and into "es_rfoot"/"es_lfoot" the ankles a
// second time. So "head" is read as the nose only in a row where the two
// eyes are not both visible, and a foot's end site as its big toe only where
// it differs from the ankle (ApplyMocapNetConverterRules): in MocapNET's own OpenPose
// sample (dataset/sample.csv) "head" is the eyes' midpoint and the end sites
// are the ankles in every row.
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

// The rules above on one row of internal-format (x, y, visibility)
// triplets as read: hides "head" where both eyes are visible and a big toe
// that sits exactly on its ankle.
void ApplyMocapNetConverterRules(std::vector<float>* body) {
  auto visible = [&](int p) { return (*body)[3 * p + 2] > 0.0f; };
  auto hide = [&](int p) { std::fill_n(body->begin() + 3 * p, 3, 0.0f); };
  if (visible(keypoints::kLEye) && visible(keypoints::kREye)) hide(keypoints::kNose);
  for (const auto& [toe, ankle] : {std::pair{keypoints::kRBigToe, keypoints::kRAnkle},
                                   std::pair{keypoints::kLBigToe, keypoints::kLAnkle}}) {
    if (visible(toe) && (*body)[3 * toe] == (*body)[3 * ankle] && (*body)[3 * toe + 1] == (*body)[3 * ankle + 1]) {
      hide(toe);
    }
  }
}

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
      MOCAPNET_RETURN_IF_ERROR(Points(layout_.points.data(), keypoints::kPointCount, &row->person.body));
      ApplyMocapNetConverterRules(&row->person.body);
      return Status::Ok();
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

}  // namespace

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

}  // namespace mocapnet
