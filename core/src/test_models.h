// Test fixtures shared by the core unit tests: a small random model with
// the two paper classes, keypoints of the procedural walk, and constant estimates.
#pragma once

#include <memory>
#include <random>
#include <vector>

#include "mocapnet/estimator.h"
#include "mocapnet/offline/dataset.h"
#include "mocapnet/offline/procedural.h"
#include "mocapnet/pose_model.h"
#include "test_banks.h"

namespace mocapnet::testing_models {

inline std::shared_ptr<const PoseModel> SmallModel(double lambda = 4.0) {
  std::vector<PoseClass> classes;
  const std::vector<int> channels = {3, 4, 5, 10, 20};
  for (const OrientationClass& oc : HeadingSectors(2)) {
    PoseClass c{oc.name, oc.ry_center, oc.ry_half_width, IdentityScaler(), channels,
                RandomBank(AngleBankShape(5, lambda), 7 + oc.name[0]), RandomBank(PositionBankShape(lambda), 9),
                {0.01f, 0.02f, 0.3f}, {0.1f, 0.1f, 0.05f}, {}};
    c.constants[40] = 12.5;
    classes.push_back(std::move(c));
  }
  return std::make_shared<PoseModel>(lambda, OrientationModel{IdentityScaler(), RandomBank(AngleBankShape(1, kOrientationLambda), 3)},
                                     std::move(classes), TrainingNotes{"{\"note\": \"test\"}"});
}

inline std::vector<Keypoints2D> WalkKeypoints(int count) {
  const PoseLibrary lib = ProceduralWalkLibrary(60);
  SampleGenerator gen(&lib, GeneratorOptions{}, ClassA(), 0);
  std::vector<Keypoints2D> out;
  Sample s;
  for (int i = 0; static_cast<int>(out.size()) < count; ++i) {
    if (gen.Generate(0, i, &s)) out.push_back(s.keypoints);
  }
  return out;
}

// An estimate whose every channel is `value`.
inline PoseEstimate Estimated(double value) {
  PoseEstimate e;
  e.result = FrameResult::kOk;
  e.channels.fill(value);
  return e;
}

}  // namespace mocapnet::testing_models
