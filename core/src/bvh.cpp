#include "mocapnet/bvh.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "text_scan.h"

namespace mocapnet {

namespace {

using text::IsSpace;
using text::ParseFiniteDouble;

// Splits BVH text into whitespace-separated tokens and tracks line numbers.
class Tokenizer {
 public:
  Tokenizer(std::string_view text, const std::string& source) : text_(text), source_(source) {}

  // Returns false at end of input.
  bool Next(std::string_view* token) {
    SkipSpace();
    if (pos_ >= text_.size()) return false;
    const size_t start = pos_;
    while (pos_ < text_.size() && !IsSpace(text_[pos_])) ++pos_;
    *token = text_.substr(start, pos_ - start);
    return true;
  }

  Status Expect(std::string_view wanted) {
    std::string_view token;
    if (!Next(&token)) return Error("expected '" + std::string(wanted) + "', found end of file");
    if (token != wanted) {
      return Error("expected '" + std::string(wanted) + "', found '" + std::string(token) + "'");
    }
    return Status::Ok();
  }

  Status Number(const char* what, double* value) {
    std::string_view token;
    if (!Next(&token)) return Error(std::string("expected ") + what + ", found end of file");
    if (!ParseFiniteDouble(token, value)) {
      return Error(std::string("expected ") + what + " (a finite number), found '" + std::string(token) + "'");
    }
    return Status::Ok();
  }

  Status Error(const std::string& what) const {
    return Status::InvalidArgument(source_ + ":" + std::to_string(line_) + ": " + what);
  }

  // Moves past the rest of the current line; returns the following lines.
  std::string_view RestAfterCurrentLine() {
    while (pos_ < text_.size() && text_[pos_] != '\n' && text_[pos_] != '\r') ++pos_;
    if (pos_ < text_.size() && text_[pos_] == '\r') ++pos_;
    if (pos_ < text_.size() && text_[pos_] == '\n') ++pos_;
    ++line_;
    return text_.substr(pos_);
  }

  int line() const { return line_; }

 private:
  void SkipSpace() {
    while (pos_ < text_.size() && IsSpace(text_[pos_])) {
      const char c = text_[pos_++];
      if (c == '\n' || (c == '\r' && (pos_ >= text_.size() || text_[pos_] != '\n'))) ++line_;
    }
  }

  std::string_view text_;
  const std::string& source_;
  size_t pos_ = 0;
  int line_ = 1;
};

class HierarchyParser {
 public:
  HierarchyParser(Tokenizer* tok, Armature* armature) : tok_(*tok), armature_(*armature) {}

  Status Parse() {
    MOCAPNET_RETURN_IF_ERROR(tok_.Expect("HIERARCHY"));
    std::string_view token;
    while (true) {
      if (!tok_.Next(&token)) return tok_.Error("expected ROOT or MOTION, found end of file");
      if (token == "MOTION") break;
      if (token != "ROOT") return tok_.Error("expected ROOT or MOTION, found '" + std::string(token) + "'");
      MOCAPNET_RETURN_IF_ERROR(ParseJoint(-1));
    }
    if (armature_.joint_count() == 0) return tok_.Error("the hierarchy has no ROOT");
    if (armature_.channel_count() == 0) return tok_.Error("the hierarchy declares no channels");
    return Status::Ok();
  }

 private:
  Status ParseJoint(int parent) {
    std::string_view name;
    if (!tok_.Next(&name)) return tok_.Error("expected a joint name, found end of file");
    MOCAPNET_RETURN_IF_ERROR(tok_.Expect("{"));
    Eigen::Vector3d offset;
    MOCAPNET_RETURN_IF_ERROR(ParseOffset(&offset));
    std::string_view token;
    if (!tok_.Next(&token)) return tok_.Error("expected CHANNELS, found end of file");
    std::vector<ChannelType> channels;
    if (token == "CHANNELS") {
      MOCAPNET_RETURN_IF_ERROR(ParseChannels(name, &channels));
      if (!tok_.Next(&token)) return tok_.Error("expected JOINT, End Site or '}', found end of file");
    }
    const int index = armature_.AddJoint(std::string(name), parent, offset, channels);
    while (token != "}") {
      if (token == "JOINT") {
        MOCAPNET_RETURN_IF_ERROR(ParseJoint(index));
      } else if (token == "End") {
        MOCAPNET_RETURN_IF_ERROR(tok_.Expect("Site"));
        MOCAPNET_RETURN_IF_ERROR(tok_.Expect("{"));
        MOCAPNET_RETURN_IF_ERROR(ParseOffset(&offset));
        MOCAPNET_RETURN_IF_ERROR(tok_.Expect("}"));
        armature_.AddJoint(armature_.names[index] + "/End", index, offset, {}, true);
      } else {
        return tok_.Error("expected JOINT, End Site or '}' in joint '" + armature_.names[index] +
                          "', found '" + std::string(token) + "'");
      }
      if (!tok_.Next(&token)) {
        return tok_.Error("unbalanced braces: joint '" + armature_.names[index] + "' is not closed");
      }
    }
    return Status::Ok();
  }

  Status ParseOffset(Eigen::Vector3d* offset) {
    MOCAPNET_RETURN_IF_ERROR(tok_.Expect("OFFSET"));
    for (int k = 0; k < 3; ++k) MOCAPNET_RETURN_IF_ERROR(tok_.Number("an OFFSET value", &(*offset)[k]));
    return Status::Ok();
  }

  Status ParseChannels(std::string_view joint, std::vector<ChannelType>* channels) {
    double count = 0;
    MOCAPNET_RETURN_IF_ERROR(tok_.Number("a channel count", &count));
    if (count < 0 || count > 6 || count != std::floor(count)) {
      return tok_.Error("channel count of joint '" + std::string(joint) + "' must be 0..6");
    }
    for (int k = 0; k < static_cast<int>(count); ++k) {
      std::string_view token;
      ChannelType type;
      if (!tok_.Next(&token)) return tok_.Error("expected a channel name, found end of file");
      if (!ParseChannelType(token, &type)) {
        return tok_.Error("expected a channel name (Xposition .. Zrotation), found '" + std::string(token) + "'");
      }
      for (ChannelType seen : *channels) {
        if (seen == type) return tok_.Error("joint '" + std::string(joint) + "' repeats channel " + std::string(token));
      }
      channels->push_back(type);
    }
    return Status::Ok();
  }

  Tokenizer& tok_;
  Armature& armature_;
};

// Reads "Frames: N" and "Frame Time: t" (the colon may stand apart).
Status ParseMotionHeader(Tokenizer* tok, int* frames, double* frame_time) {
  std::string_view token;
  if (!tok->Next(&token)) return tok->Error("expected 'Frames:', found end of file");
  if (token == "Frames") {
    MOCAPNET_RETURN_IF_ERROR(tok->Expect(":"));
  } else if (token != "Frames:") {
    return tok->Error("expected 'Frames:', found '" + std::string(token) + "'");
  }
  double count = 0;
  MOCAPNET_RETURN_IF_ERROR(tok->Number("the frame count", &count));
  if (count != std::floor(count) || count < 0 || count > 1e8) return tok->Error("frame count must be a whole number");
  if (count == 0) return tok->Error("the file has zero frames");
  *frames = static_cast<int>(count);
  MOCAPNET_RETURN_IF_ERROR(tok->Expect("Frame"));
  if (!tok->Next(&token)) return tok->Error("expected 'Time:', found end of file");
  if (token == "Time") {
    MOCAPNET_RETURN_IF_ERROR(tok->Expect(":"));
  } else if (token != "Time:") {
    return tok->Error("expected 'Time:', found '" + std::string(token) + "'");
  }
  MOCAPNET_RETURN_IF_ERROR(tok->Number("the frame time", frame_time));
  // The writer prints kBvhFrameTimeDecimals decimals: a shorter frame time
  // would be written as 0 and its own file refused.
  if (!(*frame_time >= 1e-8)) return tok->Error("frame time must be positive, at least 0.00000001 s");
  return Status::Ok();
}

// Reads `frames` rows into `out`, which has the channel columns and at least
// one row, and grows (up to `frames` rows) as rows arrive.
Status ParseMotionRows(std::string_view rest, int first_line, const std::string& source, int frames,
                       MotionMatrix* out) {
  const int channels = static_cast<int>(out->cols());
  int line = first_line;
  int row = 0;
  size_t pos = 0;
  auto error = [&](const std::string& what) {
    return Status::InvalidArgument(source + ":" + std::to_string(line) + ": " + what);
  };
  while (pos < rest.size()) {
    const std::string_view row_text = text::NextLine(rest, &pos);
    int column = 0;
    size_t i = 0;
    for (std::string_view token; !(token = text::NextToken(row_text, &i, IsSpace)).empty();) {
      if (row >= frames) return error("extra data after the declared " + std::to_string(frames) + " frames");
      if (column >= channels) {
        return error("frame " + std::to_string(row) + " has more than the expected " + std::to_string(channels) +
                     " values");
      }
      double v;
      if (!ParseFiniteDouble(token, &v)) {
        return error("frame " + std::to_string(row) + ", value " + std::to_string(column + 1) +
                     ": expected a finite number, found '" + std::string(token) + "'");
      }
      if (row == out->rows()) {  // doubling, up to the declared count
        out->conservativeResize(std::min<Eigen::Index>(frames, 2 * out->rows()), Eigen::NoChange);
      }
      (*out)(row, column++) = v;
    }
    if (column > 0) {
      if (column != channels) {
        return error("frame " + std::to_string(row) + " has " + std::to_string(column) + " values, expected " +
                     std::to_string(channels));
      }
      ++row;
    }
    ++line;
  }
  if (row != frames) {
    return Status::InvalidArgument(source + ":" + std::to_string(line) + ": truncated: the header declares " +
                                   std::to_string(frames) + " frames, the file has " + std::to_string(row));
  }
  return Status::Ok();
}

void AppendFixed(double v, int decimals, std::string* out) {
  // %f prints every digit before the point: up to 309 for a double, then
  // the point and the decimals (a value of 1e300 is finite and accepted).
  char buf[400];
  // Values that round to zero print as 0, never "-0.0000".
  if (std::fabs(v) < 0.5 * std::pow(10.0, -decimals)) v = 0.0;
  const int n = std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  out->append(buf, n);
}

void FormatJoint(const Armature& a, int j, int depth, std::string* out) {
  const std::string indent(depth, '\t');
  auto offset_line = [&](const std::string& ind) {
    *out += ind + "OFFSET";
    for (int k = 0; k < 3; ++k) {
      *out += ' ';
      AppendFixed(a.offsets[j][k], kBvhDecimals, out);
    }
    *out += '\n';
  };
  if (a.is_end_site[j]) {
    *out += indent + "End Site\n" + indent + "{\n";
    offset_line(indent + '\t');
    *out += indent + "}\n";
    return;
  }
  *out += indent + (a.parents[j] < 0 ? "ROOT " : "JOINT ") + a.names[j] + "\n" + indent + "{\n";
  offset_line(indent + '\t');
  *out += indent + "\tCHANNELS " + std::to_string(a.channel_counts[j]);
  for (int k = 0; k < a.channel_counts[j]; ++k) {
    *out += ' ';
    *out += ChannelTypeName(a.channel_types[a.first_channel[j] + k]);
  }
  *out += '\n';
  for (int c = j + 1; c < a.joint_count(); ++c) {
    if (a.parents[c] == j) FormatJoint(a, c, depth + 1, out);
  }
  *out += indent + "}\n";
}

}  // namespace

Result<Motion> ParseBvh(std::string_view text, const std::string& source) {
  Motion motion;
  Tokenizer tok(text, source);
  HierarchyParser hierarchy(&tok, &motion.armature);
  MOCAPNET_RETURN_IF_ERROR(hierarchy.Parse());
  int frames = 0;
  MOCAPNET_RETURN_IF_ERROR(ParseMotionHeader(&tok, &frames, &motion.frame_time));
  const int first_line = tok.line() + 1;
  std::string_view rest = tok.RestAfterCurrentLine();
  // Not frames x channels at once: a 200-byte file may declare 10^8 frames.
  // ParseMotionRows grows the matrix with the rows the text really holds.
  constexpr int kFirstRows = 1024;
  motion.frames.resize(std::min(frames, kFirstRows), motion.armature.channel_count());
  MOCAPNET_RETURN_IF_ERROR(ParseMotionRows(rest, first_line, source, frames, &motion.frames));
  return motion;
}

Result<std::string> ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::NotFound(path + ": cannot open for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Status::IoError(path + ": read failed");
  return ss.str();
}

Result<Motion> ReadBvhFile(const std::string& path) {
  if (std::filesystem::is_directory(path)) return Status::InvalidArgument(path + ": is a directory, not a BVH file");
  MOCAPNET_ASSIGN_OR_RETURN(const std::string text, ReadWholeFile(path));
  return ParseBvh(text, path);
}

std::string FormatBvhHierarchy(const Armature& armature) {
  std::string out = "HIERARCHY\n";
  for (int j = 0; j < armature.joint_count(); ++j) {
    if (armature.parents[j] < 0) FormatJoint(armature, j, 0, &out);
  }
  return out;
}

std::string FormatBvhMotionHeader(int frame_count, double frame_time) {
  std::string out = "MOTION\nFrames: " + std::to_string(frame_count) + "\nFrame Time: ";
  AppendFixed(frame_time, kBvhFrameTimeDecimals, &out);
  out += '\n';
  return out;
}

void AppendBvhRow(const double* values, int count, std::string* out) {
  for (int c = 0; c < count; ++c) {
    if (c) *out += ' ';
    AppendFixed(values[c], kBvhDecimals, out);
  }
  *out += '\n';
}

std::string FormatBvh(const Motion& motion) {
  std::string out = FormatBvhHierarchy(motion.armature);
  out += FormatBvhMotionHeader(motion.frame_count(), motion.frame_time);
  out.reserve(out.size() + static_cast<size_t>(motion.frames.size()) * 10);
  for (int f = 0; f < motion.frame_count(); ++f) {
    AppendBvhRow(motion.frames.row(f).data(), static_cast<int>(motion.frames.cols()), &out);
  }
  return out;
}

Status WriteFileAtomically(const std::string& path, std::string_view contents) {
  const std::string temp = path + ".partial";
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) return Status::IoError(path + ": cannot open for writing");
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    if (!out) {
      std::error_code ignored;
      std::filesystem::remove(temp, ignored);
      return Status::IoError(path + ": write failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(temp, path, ec);
  if (ec) {
    std::filesystem::remove(temp, ec);
    return Status::IoError(path + ": cannot rename into place");
  }
  return Status::Ok();
}

Status WriteBvhFile(const std::string& path, const Motion& motion) {
  if (motion.frames.cols() != motion.armature.channel_count()) {
    return Status::InvalidArgument(path + ": motion has " + std::to_string(motion.frames.cols()) +
                                   " channels, the armature " + std::to_string(motion.armature.channel_count()));
  }
  return WriteFileAtomically(path, FormatBvh(motion));
}

}  // namespace mocapnet
