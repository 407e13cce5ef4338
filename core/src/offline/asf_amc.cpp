#include "mocapnet/offline/asf_amc.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

#include "../text_scan.h"
#include "mocapnet/kinematics.h"

namespace mocapnet {

namespace {

constexpr double kDegreesPerRadian = 180.0 / M_PI;

struct Line {
  int number = 0;
  std::vector<std::string_view> tokens;
};

// Splits text into lines of tokens; '#' starts a comment, empty lines are
// dropped. With `parens_are_space`, '(' ')' and ',' separate tokens like
// whitespace (the ASF writes limits as "(-160.0 20.0)").
std::vector<Line> SplitLines(std::string_view input, bool parens_are_space) {
  std::vector<Line> lines;
  int number = 0;
  size_t pos = 0;
  auto separator = [&](char c) {
    return text::IsSpace(c) || (parens_are_space && (c == '(' || c == ')' || c == ','));
  };
  while (pos < input.size()) {
    std::string_view content = text::NextLine(input, &pos);
    ++number;
    if (const size_t hash = content.find('#'); hash != std::string_view::npos) content = content.substr(0, hash);
    Line line;
    line.number = number;
    size_t i = 0;
    for (std::string_view token; !(token = text::NextToken(content, &i, separator)).empty();) {
      line.tokens.push_back(token);
    }
    if (!line.tokens.empty()) lines.push_back(std::move(line));
  }
  return lines;
}

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool ParseDof(std::string_view token, AsfDof* dof) {
  static const std::pair<const char*, AsfDof> kNames[] = {
      {"tx", AsfDof::kTx}, {"ty", AsfDof::kTy}, {"tz", AsfDof::kTz}, {"rx", AsfDof::kRx},
      {"ry", AsfDof::kRy}, {"rz", AsfDof::kRz}, {"l", AsfDof::kLength}};
  const std::string lower = Lower(token);
  for (const auto& [name, value] : kNames) {
    if (lower == name) {
      *dof = value;
      return true;
    }
  }
  return false;
}

bool IsRotationDof(AsfDof d) { return d == AsfDof::kRx || d == AsfDof::kRy || d == AsfDof::kRz; }

ChannelType RotationAxis(AsfDof d) {
  return d == AsfDof::kRx ? ChannelType::kXrotation : d == AsfDof::kRy ? ChannelType::kYrotation : ChannelType::kZrotation;
}

// "XYZ" etc.: a permutation of the three axes, any case.
bool ParseAxisOrder(std::string_view token, std::string* order) {
  std::string upper(token);
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  std::string sorted = upper;
  std::sort(sorted.begin(), sorted.end());
  if (sorted != "XYZ") return false;
  *order = upper;
  return true;
}

// The rotation that applies the angles (degrees) of `angles`, named in the
// order of `order`, first to last: "XYZ" gives Rz Ry Rx.
Eigen::Matrix3d OrderedRotation(const Eigen::Vector3d& angles, const std::string& order) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  for (int k = 0; k < 3; ++k) {
    const ChannelType axis = order[k] == 'X' ? ChannelType::kXrotation
                             : order[k] == 'Y' ? ChannelType::kYrotation
                                               : ChannelType::kZrotation;
    r = AxisRotation(axis, angles[k]) * r;
  }
  return r;
}

class AsfParser {
 public:
  AsfParser(std::string_view text, const std::string& source)
      : lines_(SplitLines(text, true)), source_(source) {}

  Result<AsfSkeleton> Parse() {
    bool have_bones = false, have_hierarchy = false;
    while (at_ < lines_.size()) {
      const Line& line = lines_[at_++];
      const std::string_view key = line.tokens[0];
      if (key == ":version" || key == ":name") {
        if (key == ":name" && line.tokens.size() > 1) skeleton_.name = std::string(line.tokens[1]);
      } else if (key == ":units") {
        MOCAPNET_RETURN_IF_ERROR(ParseUnits());
      } else if (key == ":documentation") {
        while (at_ < lines_.size() && !IsSection(lines_[at_])) ++at_;
      } else if (key == ":root") {
        MOCAPNET_RETURN_IF_ERROR(ParseRoot());
      } else if (key == ":bonedata") {
        MOCAPNET_RETURN_IF_ERROR(ParseBones());
        have_bones = true;
      } else if (key == ":hierarchy") {
        if (!have_bones) return Error(line.number, "':hierarchy' before ':bonedata'");
        if (have_hierarchy) return Error(line.number, "':hierarchy' given twice");
        MOCAPNET_RETURN_IF_ERROR(ParseHierarchy(line.number));
        have_hierarchy = true;
      } else {
        return Error(line.number, "expected a section (:version, :name, :units, :documentation, :root, "
                                  ":bonedata, :hierarchy), found '" + std::string(key) + "'");
      }
    }
    const int last = lines_.empty() ? 1 : lines_.back().number;
    if (!have_bones) return Error(last, "expected a ':bonedata' section, found end of file");
    if (!have_hierarchy) return Error(last, "expected a ':hierarchy' section, found end of file");
    MOCAPNET_RETURN_IF_ERROR(CheckAttached());
    if (!skeleton_.degrees) ConvertAnglesToDegrees();
    return skeleton_;
  }

 private:
  static bool IsSection(const Line& line) { return line.tokens[0].front() == ':'; }

  Status Error(int line, const std::string& what) const {
    return Status::InvalidArgument(source_ + ":" + std::to_string(line) + ": " + what);
  }

  // Reads tokens[first .. first + count) of `line` as numbers; the line must
  // have exactly that many tokens.
  Status Numbers(const Line& line, size_t first, int count, double* out) const {
    const std::string key(line.tokens[0]);
    if (line.tokens.size() != first + count) {
      return Error(line.number, "expected " + std::to_string(count) + " number(s) after '" + key + "'");
    }
    for (int k = 0; k < count; ++k) {
      if (!text::ParseFiniteDouble(line.tokens[first + k], &out[k])) {
        return Error(line.number, "expected a finite number after '" + key + "', found '" +
                                      std::string(line.tokens[first + k]) + "'");
      }
    }
    return Status::Ok();
  }

  Status ParseUnits() {
    for (; at_ < lines_.size() && !IsSection(lines_[at_]); ++at_) {
      const Line& line = lines_[at_];
      const std::string_view key = line.tokens[0];
      if (key == "angle") {
        const std::string unit = line.tokens.size() == 2 ? Lower(line.tokens[1]) : "";
        if (unit != "deg" && unit != "rad") return Error(line.number, "expected 'angle deg' or 'angle rad'");
        skeleton_.degrees = unit == "deg";
      } else if (key == "mass" || key == "length") {
        double v;
        MOCAPNET_RETURN_IF_ERROR(Numbers(line, 1, 1, &v));
        if (v <= 0) return Error(line.number, "expected a positive " + std::string(key) + " unit");
        (key == "mass" ? skeleton_.mass : skeleton_.length) = v;
      } else {
        return Error(line.number, "expected a unit (mass, length, angle), found '" + std::string(key) + "'");
      }
    }
    return Status::Ok();
  }

  Status ParseRoot() {
    for (; at_ < lines_.size() && !IsSection(lines_[at_]); ++at_) {
      const Line& line = lines_[at_];
      const std::string_view key = line.tokens[0];
      if (key == "order") {
        skeleton_.root_order.clear();
        for (size_t k = 1; k < line.tokens.size(); ++k) {
          AsfDof dof;
          if (!ParseDof(line.tokens[k], &dof) || dof == AsfDof::kLength) {
            return Error(line.number, "expected a root channel (TX TY TZ RX RY RZ), found '" +
                                          std::string(line.tokens[k]) + "'");
          }
          if (std::count(skeleton_.root_order.begin(), skeleton_.root_order.end(), dof)) {
            return Error(line.number, "root order repeats '" + std::string(line.tokens[k]) + "'");
          }
          skeleton_.root_order.push_back(dof);
        }
      } else if (key == "axis") {
        if (line.tokens.size() != 2 || !ParseAxisOrder(line.tokens[1], &skeleton_.root_axis_order)) {
          return Error(line.number, "expected 'axis' and a rotation order such as XYZ");
        }
      } else if (key == "position" || key == "orientation") {
        Eigen::Vector3d& v = key == "position" ? skeleton_.root_position : skeleton_.root_orientation;
        MOCAPNET_RETURN_IF_ERROR(Numbers(line, 1, 3, v.data()));
      } else {
        return Error(line.number, "expected order, axis, position or orientation in ':root', found '" +
                                      std::string(key) + "'");
      }
    }
    return Status::Ok();
  }

  Status ParseBones() {
    while (at_ < lines_.size() && !IsSection(lines_[at_])) {
      const Line& begin = lines_[at_++];
      if (begin.tokens[0] != "begin" || begin.tokens.size() != 1) {
        return Error(begin.number, "expected 'begin' of a bone, found '" + std::string(begin.tokens[0]) + "'");
      }
      AsfBone bone;
      bone.line = begin.number;
      MOCAPNET_RETURN_IF_ERROR(ParseBone(&bone));
      if (skeleton_.FindBone(bone.name) >= 0) return Error(begin.number, "bone '" + bone.name + "' defined twice");
      skeleton_.bones.push_back(std::move(bone));
    }
    return Status::Ok();
  }

  Status ParseBone(AsfBone* bone) {
    bool have_length = false, have_direction = false;
    while (true) {
      if (at_ >= lines_.size() || IsSection(lines_[at_])) {
        const int where = at_ < lines_.size() ? lines_[at_].number : lines_.back().number;
        return Error(where, "expected 'end' of the bone that begins at line " + std::to_string(bone->line));
      }
      const Line& line = lines_[at_++];
      const std::string_view key = line.tokens[0];
      if (key == "end") break;
      if (key == "id") {
        double id;
        MOCAPNET_RETURN_IF_ERROR(Numbers(line, 1, 1, &id));
        bone->id = static_cast<int>(id);
      } else if (key == "name") {
        if (line.tokens.size() != 2) return Error(line.number, "expected one bone name after 'name'");
        bone->name = std::string(line.tokens[1]);
        if (bone->name == "root") return Error(line.number, "a bone cannot be called 'root'");
      } else if (key == "direction") {
        MOCAPNET_RETURN_IF_ERROR(Numbers(line, 1, 3, bone->direction.data()));
        have_direction = true;
      } else if (key == "length") {
        MOCAPNET_RETURN_IF_ERROR(Numbers(line, 1, 1, &bone->length));
        if (bone->length < 0) return Error(line.number, "expected a length >= 0");
        have_length = true;
      } else if (key == "axis") {
        if (line.tokens.size() != 5 || !ParseAxisOrder(line.tokens[4], &bone->axis_order)) {
          return Error(line.number, "expected 'axis', three angles and a rotation order such as XYZ");
        }
        Line angles = line;
        angles.tokens.pop_back();
        MOCAPNET_RETURN_IF_ERROR(Numbers(angles, 1, 3, bone->axis.data()));
      } else if (key == "dof") {
        MOCAPNET_RETURN_IF_ERROR(ParseBoneDofs(line, bone));
      } else if (key == "limits") {
        MOCAPNET_RETURN_IF_ERROR(ParseLimits(line, bone));
      } else if (key == "bodymass" || key == "cofmass") {
        double ignored;
        MOCAPNET_RETURN_IF_ERROR(Numbers(line, 1, 1, &ignored));
      } else {
        return Error(line.number, "expected id, name, direction, length, axis, dof, limits or end in a bone, "
                                  "found '" + std::string(key) + "'");
      }
    }
    if (bone->name.empty()) return Error(bone->line, "the bone has no 'name'");
    if (!have_length || !have_direction) {
      return Error(bone->line, "bone '" + bone->name + "' needs a 'direction' and a 'length'");
    }
    const double norm = bone->direction.norm();
    if (norm < 1e-9 && bone->length > 0) return Error(bone->line, "bone '" + bone->name + "' has a zero direction");
    if (norm >= 1e-9) bone->direction /= norm;
    return Status::Ok();
  }

  Status ParseBoneDofs(const Line& line, AsfBone* bone) const {
    if (line.tokens.size() < 2) return Error(line.number, "expected at least one dof after 'dof'");
    for (size_t k = 1; k < line.tokens.size(); ++k) {
      AsfDof dof;
      const std::string token(line.tokens[k]);
      if (!ParseDof(token, &dof)) return Error(line.number, "expected a dof (rx ry rz tx ty tz l), found '" + token + "'");
      if (!IsRotationDof(dof)) {
        return Error(line.number, "unsupported dof '" + token + "' (bones may only rotate: rx ry rz)");
      }
      if (std::count(bone->dofs.begin(), bone->dofs.end(), dof)) {
        return Error(line.number, "dof '" + token + "' given twice");
      }
      bone->dofs.push_back(dof);
    }
    return Status::Ok();
  }

  // "limits (lo hi)" on this line and "(lo hi)" on the following lines, one
  // pair per dof; "inf" / "-inf" are unbounded.
  Status ParseLimits(const Line& first, AsfBone* bone) {
    if (bone->dofs.empty()) return Error(first.number, "'limits' before 'dof'");
    std::vector<double> values;
    auto take = [&](const Line& line, size_t from) -> Status {
      for (size_t k = from; k < line.tokens.size(); ++k) {
        const std::string lower = Lower(line.tokens[k]);
        double v;
        if (lower == "inf" || lower == "+inf") {
          v = HUGE_VAL;
        } else if (lower == "-inf") {
          v = -HUGE_VAL;
        } else if (!text::ParseFiniteDouble(line.tokens[k], &v)) {
          return Error(line.number, "expected a limit (a finite number, inf or -inf), found '" +
                                        std::string(line.tokens[k]) + "'");
        }
        values.push_back(v);
      }
      return Status::Ok();
    };
    MOCAPNET_RETURN_IF_ERROR(take(first, 1));
    const size_t wanted = 2 * bone->dofs.size();
    while (values.size() < wanted && at_ < lines_.size() && LooksNumeric(lines_[at_].tokens[0])) {
      MOCAPNET_RETURN_IF_ERROR(take(lines_[at_++], 0));
    }
    if (values.size() != wanted) {
      return Error(first.number, "expected " + std::to_string(bone->dofs.size()) +
                                     " limit pair(s), one per dof, found " + std::to_string(values.size()) +
                                     " value(s)");
    }
    for (size_t k = 0; k < bone->dofs.size(); ++k) {
      if (values[2 * k] > values[2 * k + 1]) return Error(first.number, "a limit's lower bound exceeds its upper");
      bone->limits.emplace_back(values[2 * k], values[2 * k + 1]);
    }
    return Status::Ok();
  }

  static bool LooksNumeric(std::string_view token) {
    const char c = token.front();
    return std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '+' || c == '.' || Lower(token) == "inf";
  }

  Status ParseHierarchy(int section_line) {
    if (at_ >= lines_.size() || lines_[at_].tokens[0] != "begin") {
      return Error(at_ < lines_.size() ? lines_[at_].number : section_line, "expected 'begin' after ':hierarchy'");
    }
    ++at_;
    attached_.assign(skeleton_.bones.size(), false);
    while (true) {
      if (at_ >= lines_.size() || IsSection(lines_[at_])) {
        return Error(at_ < lines_.size() ? lines_[at_].number : lines_.back().number,
                     "expected 'end' of ':hierarchy'");
      }
      const Line& line = lines_[at_++];
      if (line.tokens[0] == "end") return Status::Ok();
      const std::string parent_name(line.tokens[0]);
      const int parent = parent_name == "root" ? -1 : skeleton_.FindBone(parent_name);
      if (parent_name != "root" && parent < 0) return Error(line.number, "unknown bone '" + parent_name + "'");
      if (line.tokens.size() < 2) return Error(line.number, "expected '" + parent_name + "' and its child bones");
      for (size_t k = 1; k < line.tokens.size(); ++k) {
        const std::string child_name(line.tokens[k]);
        const int child = skeleton_.FindBone(child_name);
        if (child < 0) return Error(line.number, "unknown bone '" + child_name + "'");
        AsfBone& bone = skeleton_.bones[child];
        if (attached_[child]) return Error(line.number, "bone '" + child_name + "' is given a parent twice");
        attached_[child] = true;
        bone.parent = parent;
        (parent < 0 ? skeleton_.root_children : skeleton_.bones[parent].children).push_back(child);
      }
    }
  }

  // Every bone must hang from the root (a bone outside it, or in a cycle, is
  // never reached).
  Status CheckAttached() const {
    std::vector<bool> reached(skeleton_.bones.size(), false);
    std::vector<int> stack = skeleton_.root_children;
    while (!stack.empty()) {
      const int b = stack.back();
      stack.pop_back();
      if (reached[b]) continue;
      reached[b] = true;
      for (int c : skeleton_.bones[b].children) stack.push_back(c);
    }
    for (size_t b = 0; b < reached.size(); ++b) {
      if (!reached[b]) {
        return Error(skeleton_.bones[b].line, "bone '" + skeleton_.bones[b].name + "' is not attached to the root in ':hierarchy'");
      }
    }
    return Status::Ok();
  }

  void ConvertAnglesToDegrees() {
    skeleton_.root_orientation *= kDegreesPerRadian;
    for (AsfBone& bone : skeleton_.bones) {
      bone.axis *= kDegreesPerRadian;
      for (size_t k = 0; k < bone.limits.size(); ++k) {
        if (IsRotationDof(bone.dofs[k])) {
          bone.limits[k].first *= kDegreesPerRadian;
          bone.limits[k].second *= kDegreesPerRadian;
        }
      }
    }
  }

  std::vector<Line> lines_;
  size_t at_ = 0;
  const std::string& source_;
  AsfSkeleton skeleton_;
  std::vector<bool> attached_;
};

bool HasRotation(const std::vector<AsfDof>& dofs) { return std::any_of(dofs.begin(), dofs.end(), IsRotationDof); }

// The rotation of dof values `values` (degrees) applied in dof order.
Eigen::Matrix3d DofRotation(const std::vector<AsfDof>& dofs, const double* values) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  for (size_t k = 0; k < dofs.size(); ++k) {
    if (IsRotationDof(dofs[k])) m = AxisRotation(RotationAxis(dofs[k]), values[k]) * m;
  }
  return m;
}

// Turns one frame of dof values into a motion row of AsfArmature.
class AmcRowWriter {
 public:
  AmcRowWriter(const AsfSkeleton& skeleton, const Armature& armature) : skeleton_(skeleton), armature_(armature) {
    root_axis_ = OrderedRotation(skeleton.root_orientation, skeleton.root_axis_order);
    for (const AsfBone& bone : skeleton.bones) {
      joints_.push_back(armature.FindJoint(bone.name));
      axes_.push_back(OrderedRotation(bone.axis, bone.axis_order));
    }
  }

  // root: values in root_order; bones[b]: values in the bone's dof order.
  void Write(const std::vector<double>& root, const std::vector<std::vector<double>>& bones, double* row) const {
    static const ChannelType kPositions[3] = {ChannelType::kXposition, ChannelType::kYposition,
                                              ChannelType::kZposition};
    for (size_t k = 0; k < skeleton_.root_order.size(); ++k) {
      const AsfDof d = skeleton_.root_order[k];
      if (!IsRotationDof(d)) row[armature_.FindChannel(0, kPositions[static_cast<int>(d)])] = root[k];
    }
    SetLocalRotation(armature_, 0,
                     root_axis_ * DofRotation(skeleton_.root_order, root.data()) * root_axis_.transpose(), row);
    for (size_t b = 0; b < skeleton_.bones.size(); ++b) {
      const AsfBone& bone = skeleton_.bones[b];
      if (!HasRotation(bone.dofs)) continue;
      SetLocalRotation(armature_, joints_[b], axes_[b] * DofRotation(bone.dofs, bones[b].data()) * axes_[b].transpose(),
                       row);
    }
  }

 private:
  const AsfSkeleton& skeleton_;
  const Armature& armature_;
  Eigen::Matrix3d root_axis_;
  std::vector<int> joints_;
  std::vector<Eigen::Matrix3d> axes_;
};

class AmcParser {
 public:
  AmcParser(std::string_view text, const std::string& source, const AsfSkeleton& skeleton)
      : lines_(SplitLines(text, false)), source_(source), skeleton_(skeleton), degrees_(skeleton.degrees) {}

  Result<Motion> Parse() {
    Motion motion;
    motion.armature = AsfArmature(skeleton_);
    motion.frame_time = kAmcFrameTime;
    const AmcRowWriter writer(skeleton_, motion.armature);
    root_.assign(skeleton_.root_order.size(), 0.0);
    for (const AsfBone& bone : skeleton_.bones) bones_.emplace_back(bone.dofs.size(), 0.0);
    seen_.assign(skeleton_.bones.size() + 1, false);
    std::vector<double> rows;
    const int channels = motion.armature.channel_count();
    int frames = 0;
    for (const Line& line : lines_) {
      const std::string_view first = line.tokens[0];
      if (first.front() == ':') {
        MOCAPNET_RETURN_IF_ERROR(Keyword(line, frames));
      } else if (line.tokens.size() == 1 && std::all_of(first.begin(), first.end(),
                                                         [](char c) { return c >= '0' && c <= '9'; })) {
        if (frames > 0) MOCAPNET_RETURN_IF_ERROR(FinishFrame(line.number, frames, writer, channels, &rows));
        if (first != std::to_string(frames + 1)) {
          return Error(line.number, "expected frame number " + std::to_string(frames + 1) + ", found '" +
                                        std::string(first) + "'");
        }
        ++frames;
        std::fill(seen_.begin(), seen_.end(), false);
      } else {
        if (frames == 0) return Error(line.number, "expected a frame number, found '" + std::string(first) + "'");
        MOCAPNET_RETURN_IF_ERROR(BoneValues(line, frames));
      }
    }
    const int last = lines_.empty() ? 1 : lines_.back().number;
    if (frames == 0) return Error(last, "the file has zero frames");
    MOCAPNET_RETURN_IF_ERROR(FinishFrame(last, frames, writer, channels, &rows));
    motion.frames = Eigen::Map<MotionMatrix>(rows.data(), frames, channels);
    return motion;
  }

 private:
  Status Error(int line, const std::string& what) const {
    return Status::InvalidArgument(source_ + ":" + std::to_string(line) + ": " + what);
  }

  Status Keyword(const Line& line, int frames) {
    if (frames > 0) return Error(line.number, "expected a bone or a frame number, found '" + std::string(line.tokens[0]) + "'");
    const std::string_view key = line.tokens[0];
    if (key == ":FULLY-SPECIFIED") {
      fully_specified_ = true;
    } else if (key == ":DEGREES" || key == ":RADIANS") {
      degrees_ = key == ":DEGREES";
    } else {
      return Error(line.number, "expected :FULLY-SPECIFIED, :DEGREES or :RADIANS, found '" + std::string(key) + "'");
    }
    return Status::Ok();
  }

  Status BoneValues(const Line& line, int frame) {
    const std::string name(line.tokens[0]);
    const int bone = name == "root" ? -1 : skeleton_.FindBone(name);
    if (name != "root" && bone < 0) return Error(line.number, "frame " + std::to_string(frame) + ": unknown bone '" + name + "'");
    const std::vector<AsfDof>& dofs = bone < 0 ? skeleton_.root_order : skeleton_.bones[bone].dofs;
    std::vector<double>& values = bone < 0 ? root_ : bones_[bone];
    if (seen_[bone + 1]) return Error(line.number, "frame " + std::to_string(frame) + ": bone '" + name + "' given twice");
    seen_[bone + 1] = true;
    if (line.tokens.size() - 1 != dofs.size()) {
      return Error(line.number, "frame " + std::to_string(frame) + ": bone '" + name + "' has " +
                                    std::to_string(line.tokens.size() - 1) + " values, expected " +
                                    std::to_string(dofs.size()) + " (its dofs)");
    }
    for (size_t k = 0; k < dofs.size(); ++k) {
      double v;
      if (!text::ParseFiniteDouble(line.tokens[k + 1], &v)) {
        return Error(line.number, "frame " + std::to_string(frame) + ": bone '" + name +
                                      "': expected a finite number, found '" + std::string(line.tokens[k + 1]) + "'");
      }
      values[k] = (IsRotationDof(dofs[k]) && !degrees_) ? v * kDegreesPerRadian : v;
    }
    return Status::Ok();
  }

  // Checks that a fully specified frame named every bone with dofs, then
  // appends its row.
  Status FinishFrame(int line, int frame, const AmcRowWriter& writer, int channels, std::vector<double>* rows) {
    if (fully_specified_) {
      if (!seen_[0] && !skeleton_.root_order.empty()) return Missing(line, frame, "root");
      for (size_t b = 0; b < skeleton_.bones.size(); ++b) {
        if (!seen_[b + 1] && !skeleton_.bones[b].dofs.empty()) return Missing(line, frame, skeleton_.bones[b].name);
      }
    }
    rows->resize(rows->size() + channels, 0.0);
    writer.Write(root_, bones_, rows->data() + rows->size() - channels);
    return Status::Ok();
  }

  Status Missing(int line, int frame, const std::string& bone) const {
    return Error(line, "truncated or incomplete: frame " + std::to_string(frame) + " has no values for bone '" + bone +
                           "' (the file is :FULLY-SPECIFIED)");
  }

  std::vector<Line> lines_;
  const std::string& source_;
  const AsfSkeleton& skeleton_;
  bool degrees_;
  bool fully_specified_ = false;
  std::vector<double> root_;
  std::vector<std::vector<double>> bones_;
  std::vector<bool> seen_;  // [0] the root, [b + 1] bone b, in the current frame
};

}  // namespace

int AsfSkeleton::FindBone(std::string_view name) const {
  for (size_t b = 0; b < bones.size(); ++b) {
    if (bones[b].name == name) return static_cast<int>(b);
  }
  return -1;
}

Result<AsfSkeleton> ParseAsf(std::string_view text, const std::string& source) {
  return AsfParser(text, source).Parse();
}

Result<AsfSkeleton> ReadAsfFile(const std::string& path) {
  MOCAPNET_ASSIGN_OR_RETURN(const std::string text, ReadWholeFile(path));
  return ParseAsf(text, path);
}

double MillimetresPerAsfUnit(const AsfSkeleton& skeleton) { return 25.4 / skeleton.length; }

Armature AsfArmature(const AsfSkeleton& skeleton) {
  using C = ChannelType;
  const std::vector<C> root = {C::kXposition, C::kYposition, C::kZposition, C::kZrotation, C::kYrotation, C::kXrotation};
  const std::vector<C> rotating = {C::kZrotation, C::kYrotation, C::kXrotation};
  Armature a;
  a.AddJoint("root", -1, skeleton.root_position, root);
  auto add = [&](auto&& self, int b, int parent, const Eigen::Vector3d& offset) -> void {
    const AsfBone& bone = skeleton.bones[b];
    const int j = a.AddJoint(bone.name, parent, offset, HasRotation(bone.dofs) ? rotating : std::vector<C>{});
    const Eigen::Vector3d end = bone.direction * bone.length;
    for (int c : bone.children) self(self, c, j, end);
    if (bone.children.empty()) a.AddJoint(bone.name + "/End", j, end, {}, true);
  };
  for (int b : skeleton.root_children) add(add, b, 0, Eigen::Vector3d::Zero());
  return a;
}

Result<Motion> ParseAmc(std::string_view text, const std::string& source, const AsfSkeleton& skeleton) {
  return AmcParser(text, source, skeleton).Parse();
}

Result<Motion> ReadAmcFile(const std::string& amc_path, const std::string& asf_path) {
  MOCAPNET_ASSIGN_OR_RETURN(const AsfSkeleton skeleton, ReadAsfFile(asf_path));
  MOCAPNET_ASSIGN_OR_RETURN(const std::string text, ReadWholeFile(amc_path));
  return ParseAmc(text, amc_path, skeleton);
}

Result<std::string> FindAsfFor(const std::string& amc_path) {
  namespace fs = std::filesystem;
  const fs::path amc(amc_path);
  const std::string stem = amc.stem().string();
  const fs::path dir = amc.has_parent_path() ? amc.parent_path() : fs::path(".");
  const fs::path named = dir / (stem.substr(0, stem.find('_')) + ".asf");
  std::error_code ec;
  if (fs::is_regular_file(named, ec)) return named.string();
  std::vector<fs::path> found;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    if (e.path().extension() == ".asf") found.push_back(e.path());
  }
  if (found.size() == 1) return found[0].string();
  return Status::NotFound(amc_path + ": no skeleton file " + named.string() +
                          (found.empty() ? " and no other .asf beside it" : " and several other .asf files beside it") +
                          " (give --asf)");
}

}  // namespace mocapnet
