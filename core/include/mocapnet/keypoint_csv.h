// MocapNET's CSV files (the columns are described in keypoint_io.h): the
// rows as written, grouped into frames. keypoint_io.h's ParseMocapNetCsv
// applies the coordinate rule on top.
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "mocapnet/keypoint_io.h"
#include "mocapnet/status.h"

namespace mocapnet {

// The frames of a CSV's text, coordinates as written (MocapNET's are
// normalized); errors name `source`, the line and the column.
Result<std::vector<KeypointFrame>> ParseMocapNetCsvAsWritten(std::string_view text, const std::string& source);

}  // namespace mocapnet
