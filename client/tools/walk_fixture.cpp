// mocapnet-walk-fixture OUT: writes the generated walk the client sends when
// it has no keypoint file (mocapnet/client/session.h, GeneratedWalkFrames)
// as a C++ initializer list, OUT (the build runs it; client/CMakeLists.txt).
//
// The walk: kFrames samples of the procedural walk (offline/procedural.h)
// through the training generator (offline/dataset.h, class A, seed 1, no
// pixel noise, no dropped points) with the default camera of a 1920 x 1080
// frame. Each frame is 57 (u, v, confidence) triplets in normalized camera
// coordinates ((x - cx)/fx, (y - cy)/fy; keypoints.h), a hidden point
// (0, 0, 0); floats as hexadecimal literals, so the client reads back
// exactly the generator's values. Generating it here keeps the training
// library out of the client library, which links only the runtime core.
#include <cstdio>
#include <string>

#include "mocapnet/camera.h"
#include "mocapnet/offline/dataset.h"
#include "mocapnet/offline/procedural.h"

namespace {

constexpr int kFrames = 256;
constexpr int kWalkPoses = 120;

int Run(const std::string& out_path) {
  using namespace mocapnet;
  const PoseLibrary library = ProceduralWalkLibrary(kWalkPoses);
  GeneratorOptions options;
  options.camera = Camera::ForFrame(1920, 1080);
  options.max_noise_pixels = 0;
  options.drop_probability = 0;
  const SampleGenerator generator(&library, options, ClassA(), 0);
  const std::string temp = out_path + ".tmp";
  std::FILE* out = std::fopen(temp.c_str(), "w");
  if (out == nullptr) {
    std::fprintf(stderr, "mocapnet-walk-fixture: %s: cannot open for writing\n", temp.c_str());
    return 1;
  }
  std::fprintf(out, "// Written by mocapnet-walk-fixture (client/tools/walk_fixture.cpp); do not edit.\n");
  int written = 0;
  Sample sample;
  for (std::int64_t i = 0; written < kFrames && i < 100LL * kFrames; ++i) {
    if (!generator.Generate(0, i, &sample)) continue;
    const Keypoints2D& k = sample.keypoints;
    for (int p = 0; p < keypoints::kPointCount; ++p) {
      std::fprintf(out, "%af, %af, %af,%s", k.u(p), k.v(p), k.confidence(p), p + 1 == keypoints::kPointCount ? "\n" : " ");
    }
    ++written;
  }
  const bool ok = std::fclose(out) == 0 && written == kFrames && std::rename(temp.c_str(), out_path.c_str()) == 0;
  if (!ok) {
    std::fprintf(stderr, "mocapnet-walk-fixture: %s: %d of %d frames written\n", out_path.c_str(), written, kFrames);
    std::remove(temp.c_str());
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: mocapnet-walk-fixture OUT.inc\n");
    return 2;
  }
  return Run(argv[1]);
}
