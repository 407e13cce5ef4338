// BVH text: ParseBvh must refuse bad input with a Status, and whatever it
// accepts must survive FormatBvh and parse again to the same shape.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "mocapnet/bvh.h"

using namespace mocapnet;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  Result<Motion> motion = ParseBvh(text, "fuzz input");
  if (!motion.ok()) return 0;
  const std::string written = FormatBvh(*motion);
  Result<Motion> again = ParseBvh(written, "round trip");
  if (!again.ok()) {
    std::fprintf(stderr, "FormatBvh wrote what ParseBvh refuses: %s\n", again.status().ToString().c_str());
    std::abort();
  }
  if (again->frames.rows() != motion->frames.rows() || again->frames.cols() != motion->frames.cols() ||
      again->armature.joint_count() != motion->armature.joint_count()) {
    std::fprintf(stderr, "the round trip changed the shape\n");
    std::abort();
  }
  return 0;
}
