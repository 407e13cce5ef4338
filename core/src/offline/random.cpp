#include "mocapnet/offline/random.h"

#include <cmath>

namespace mocapnet::offline {

namespace {
constexpr std::uint64_t kGoldenGamma = 0x9E3779B97F4A7C15ull;
constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kTwoToMinus32 = 1.0 / 4294967296.0;
constexpr double kTwoToMinus53 = 1.0 / 9007199254740992.0;
}  // namespace

std::uint64_t SplitMix64(std::uint64_t x) {
  std::uint64_t z = x + kGoldenGamma;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::uint64_t SplitMix64Next(std::uint64_t* state) {
  const std::uint64_t out = SplitMix64(*state);
  *state += kGoldenGamma;
  return out;
}

Random Random::FromSeed(std::uint64_t seed) {
  std::uint64_t x = seed;
  const std::uint64_t init_state = SplitMix64Next(&x);
  const std::uint64_t stream = SplitMix64Next(&x);
  Random r(0, (stream << 1) | 1u);
  r.Next();
  r.state_ += init_state;
  r.Next();
  return r;
}

std::uint32_t Random::Next() {
  const std::uint64_t old = state_;
  state_ = old * 6364136223846793005ull + inc_;
  const std::uint32_t xorshifted = static_cast<std::uint32_t>(((old >> 18u) ^ old) >> 27u);
  const std::uint32_t rot = static_cast<std::uint32_t>(old >> 59u);
  return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
}

double Random::Uniform01() {
  const std::uint64_t high = Next();
  const std::uint64_t bits = (high << 32) | Next();
  return static_cast<double>(bits >> 11) * kTwoToMinus53;
}

std::uint32_t Random::Below(std::uint32_t n) {
  // 2^32 mod n: the draws below it would make the low residues more likely.
  const std::uint32_t threshold = static_cast<std::uint32_t>(-n) % n;
  for (;;) {
    const std::uint32_t r = Next();
    if (r >= threshold) return r % n;
  }
}

double Random::Normal() {
  const double u1 = (static_cast<double>(Next()) + 1.0) * kTwoToMinus32;  // (0, 1]
  const double u2 = static_cast<double>(Next()) * kTwoToMinus32;          // [0, 1)
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
}

}  // namespace mocapnet::offline
