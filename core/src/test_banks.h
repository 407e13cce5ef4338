// Random encoder banks and an identity scaler for test models (the unit
// tests' SmallModel in test_models.h, the fuzzers' tiny model in fuzz/):
// runtime headers only, so the fuzz build needs no offline library.
#pragma once

#include <cstdint>
#include <random>
#include <utility>
#include <vector>

#include "mocapnet/mlp_bank.h"
#include "mocapnet/pose_model.h"

namespace mocapnet::testing_models {

inline MlpBank RandomBank(const MlpBankShape& shape, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> n(0.0f, 0.05f);
  MlpBankParameters p = MlpBankParameters::Zeros(shape);
  for (auto& w : p.weights) for (float& v : w) v = n(rng);
  for (auto& b : p.biases) for (float& v : b) v = n(rng);
  return std::move(MlpBank::Create(p).value());
}

inline InputScaler IdentityScaler() {
  return InputScaler{std::vector<float>(nsdm::kInputSize, 0.0f), std::vector<float>(nsdm::kInputSize, 1.0f)};
}

}  // namespace mocapnet::testing_models
