// BVH motion files: read any hierarchy, write with fixed precision.
//
// The reader accepts ROOT / JOINT / End Site hierarchies with any channel
// count and order per joint, several roots, CRLF or LF line ends, tabs and
// extra whitespace. It rejects, with "<source>:<line>: <what was expected>",
// truncated files, motion rows with the wrong number of values, non-numbers,
// NaN/Inf, unbalanced braces, duplicate channels and zero frames.
//
// The writer prints every motion value and offset with kBvhDecimals decimals
// (so ParseBvh(FormatBvh(m)) equals m to within 0.5e-kBvhDecimals) and the
// frame time with kBvhFrameTimeDecimals. File writes go to a temporary file
// that is renamed into place, so a failed write never leaves a half file.
//
// Thread safety: free functions over values; safe to call concurrently.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>

#include "mocapnet/armature.h"
#include "mocapnet/status.h"

namespace mocapnet {

// One row per frame, one column per channel.
using MotionMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Motion {
  Armature armature;
  MotionMatrix frames;
  double frame_time = 1.0 / 120.0;  // seconds

  int frame_count() const { return static_cast<int>(frames.rows()); }
};

inline constexpr int kBvhDecimals = 4;
inline constexpr int kBvhFrameTimeDecimals = 8;

// Parses BVH text; `source` names it in error messages (a path, "request body").
Result<Motion> ParseBvh(std::string_view text, const std::string& source);
Result<Motion> ReadBvhFile(const std::string& path);

// The HIERARCHY section (ending with a newline), for streaming writers.
std::string FormatBvhHierarchy(const Armature& armature);
// "MOTION\nFrames: N\nFrame Time: t\n".
std::string FormatBvhMotionHeader(int frame_count, double frame_time);
// Appends one motion row of `count` values and a newline.
void AppendBvhRow(const double* values, int count, std::string* out);

std::string FormatBvh(const Motion& motion);
Status WriteBvhFile(const std::string& path, const Motion& motion);

// Writes `contents` to `path` through a temporary file and a rename.
Status WriteFileAtomically(const std::string& path, std::string_view contents);
// Reads a whole file; the error names the path.
Result<std::string> ReadWholeFile(const std::string& path);

}  // namespace mocapnet
