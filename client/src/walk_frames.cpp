// GeneratedWalkFrames (mocapnet/client/session.h): the walk fixture that
// mocapnet-walk-fixture writes at build time (client/tools/walk_fixture.cpp),
// mapped to the pixels of the requested frame.
#include <cstddef>

#include "mocapnet/camera.h"
#include "mocapnet/client/session.h"
#include "mocapnet/keypoints.h"

namespace mocapnet::client {

namespace {

constexpr int kValuesPerFrame = 3 * keypoints::kPointCount;
constexpr float kWalk[] = {
#include "walk_frames.inc"
};
static_assert(sizeof kWalk / sizeof kWalk[0] % kValuesPerFrame == 0, "whole frames of 57 (u, v, confidence)");
constexpr int kWalkFrames = static_cast<int>(sizeof kWalk / sizeof kWalk[0]) / kValuesPerFrame;

// Frame f of the fixture; false if a visible point falls outside `camera`'s
// image (a frame narrower than the fixture's 16:9).
bool WalkFrame(int f, const Camera& camera, Keypoints2D* k) {
  const float* values = kWalk + static_cast<std::size_t>(f) * kValuesPerFrame;
  *k = Keypoints2D();
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    const float u = values[3 * p], v = values[3 * p + 1], confidence = values[3 * p + 2];
    if (confidence == 0.0f) continue;
    if (!camera.InFrame({camera.cx + camera.fx * u, camera.cy + camera.fy * v})) return false;
    k->Set(p, u, v, confidence);
  }
  return true;
}

}  // namespace

std::vector<SentFrame> GeneratedWalkFrames(int count, int width, int height) {
  const Camera camera = Camera::ForFrame(width, height);
  std::vector<SentFrame> out;
  Keypoints2D k;
  for (int f = 0; f < kWalkFrames && static_cast<int>(out.size()) < count; ++f) {
    if (WalkFrame(f, camera, &k)) out.push_back({ToBody25(k, camera)});  // one person, no detector id
  }
  return out;
}

}  // namespace mocapnet::client
