// OpenPose JSON: ParseOpenPoseJson, then ToInternal on every person it
// returns (what `mocapnet convert` does with each frame file).
#include <cstdint>
#include <string_view>

#include "mocapnet/camera.h"
#include "mocapnet/keypoint_io.h"
#include "mocapnet/openpose_json.h"
#include "mocapnet/keypoints.h"

using namespace mocapnet;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const Camera camera = Camera::ForFrame(1920, 1080);
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  Result<KeypointFrame> frame = ParseOpenPoseJson(text, "fuzz input");
  if (!frame.ok()) return 0;
  for (const DetectedPerson& person : frame->people) ToInternal(person, camera).IgnoreError();  // refusals are fine
  (void)SelectMainPerson(*frame);
  return 0;
}
