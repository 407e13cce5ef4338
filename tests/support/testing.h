// Test helpers: real keypoints (the procedural walk rendered through the
// training generator's camera, without noise) and a loopback server.
#pragma once

#include <nlohmann/json.hpp>
#include <vector>

#include "mocapnet/keypoints.h"
#include "mocapnet/offline/dataset.h"
#include "mocapnet/offline/procedural.h"

namespace mocapnet::server::testing {

struct WalkFrames {
  Camera camera;
  std::vector<DetectedPerson> people;  // BODY25 + hands, pixels
};

// `count` different frames of a walk, at random headings, seen by the
// default camera of a width x height frame.
inline WalkFrames MakeWalkFrames(int count, int width = 1920, int height = 1080) {
  static const PoseLibrary library = ProceduralWalkLibrary(120);
  GeneratorOptions options;
  options.camera = Camera::ForFrame(width, height);
  options.max_noise_pixels = 0;
  options.drop_probability = 0;
  options.seed = 7;
  const SampleGenerator generator(&library, options, ClassA(), 0);
  WalkFrames out{options.camera, {}};
  Sample sample;
  for (int i = 0; static_cast<int>(out.people.size()) < count; ++i) {
    if (generator.Generate(0, i, &sample)) out.people.push_back(ToBody25(sample.keypoints, options.camera));
  }
  return out;
}

// A person as the service's "frames" entries spell it.
inline nlohmann::json PersonJson(const DetectedPerson& p) {
  return {{"body", p.body}, {"left_hand", p.left_hand}, {"right_hand", p.right_hand}};
}

inline nlohmann::json FramesJson(const WalkFrames& walk, int first, int count) {
  nlohmann::json frames = nlohmann::json::array();
  for (int i = first; i < first + count; ++i) frames.push_back(PersonJson(walk.people[i % walk.people.size()]));
  return frames;
}

}  // namespace mocapnet::server::testing
