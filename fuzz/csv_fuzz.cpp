// MocapNET CSV (both header styles, every coordinate choice): ParseMocapNetCsv,
// then ToInternal on every person it returns.
#include <cstdint>
#include <string_view>

#include "mocapnet/camera.h"
#include "mocapnet/keypoint_io.h"
#include "mocapnet/keypoints.h"

using namespace mocapnet;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const Camera camera = Camera::ForFrame(1920, 1080);
  if (size == 0) return 0;
  // The first byte picks the coordinates, as --coordinates would.
  const Coordinates coordinates[] = {Coordinates::kAuto, Coordinates::kNormalized, Coordinates::kPixels};
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  Result<KeypointInput> input = ParseMocapNetCsv(text, "fuzz input", {1920, 1080, coordinates[data[0] % 3]});
  if (!input.ok()) return 0;
  for (const KeypointFrame& frame : input->frames) {
    for (const DetectedPerson& person : frame.people) ToInternal(person, camera).IgnoreError();  // refusals are fine
  }
  return 0;
}
