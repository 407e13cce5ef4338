// MocapNET CSV: ParseMocapNetCsv, then ToInternal on every person it returns.
#include <cstdint>
#include <string_view>

#include "mocapnet/camera.h"
#include "mocapnet/keypoint_io.h"
#include "mocapnet/keypoints.h"

using namespace mocapnet;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const Camera camera = Camera::ForFrame(1920, 1080);
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  Result<std::vector<KeypointFrame>> frames = ParseMocapNetCsv(text, "fuzz input", 1920, 1080);
  if (!frames.ok()) return 0;
  for (const KeypointFrame& frame : *frames) {
    for (const DetectedPerson& person : frame.people) (void)ToInternal(person, camera);
  }
  return 0;
}
