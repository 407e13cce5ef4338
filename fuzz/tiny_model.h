// A tiny random model (the fuzzers' own, so they need neither the shipped
// weights nor the offline library): lambda 50 makes the class networks a
// few units wide, so a forward pass costs little beside the fixed-size
// orientation encoder, and the class files are small seeds.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "mocapnet/pose_model.h"
#include "test_banks.h"  // core/src

namespace mocapnet::fuzzing {

inline constexpr double kTinyLambda = 50.0;

// Classes B (back, heading 0 +- 90) and C (front, 180 +- 90), as trained models have.
inline std::shared_ptr<const PoseModel> TinyModel() {
  using testing_models::IdentityScaler;
  using testing_models::RandomBank;
  const std::vector<int> channels = {3, 4, 5, 10, 20};
  std::vector<PoseClass> classes;
  for (const auto& [name, center] : {std::pair{"B", 0.0}, std::pair{"C", 180.0}}) {
    PoseClass c{name, center, 90.0, IdentityScaler(), channels,
                RandomBank(AngleBankShape(static_cast<int>(channels.size()), kTinyLambda), 7 + name[0]),
                RandomBank(PositionBankShape(kTinyLambda), 9), {0.01f, 0.02f, 0.3f}, {0.1f, 0.1f, 0.05f}, {}};
    c.constants[40] = 12.5;
    classes.push_back(std::move(c));
  }
  return std::make_shared<PoseModel>(
      kTinyLambda, OrientationModel{IdentityScaler(), RandomBank(AngleBankShape(1, kOrientationLambda), 3)},
      std::move(classes), TrainingNotes{"{\"note\": \"fuzz\"}"});
}

// A fresh directory under /dev/shm (memory, so per-input file writes stay
// cheap) or /tmp, removed when the process exits.
inline std::string TempDirectory(const char* name) {
  static std::string made;
  const std::string base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : "/tmp";
  std::string pattern = base + "/mocapnet-" + name + "-XXXXXX";
  if (!mkdtemp(pattern.data())) {
    std::perror("mkdtemp");
    std::abort();
  }
  made = pattern;
  std::atexit([] { std::filesystem::remove_all(made); });
  return made;
}

}  // namespace mocapnet::fuzzing
