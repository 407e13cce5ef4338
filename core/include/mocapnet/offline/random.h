// Random: the random numbers of the offline code (training data, training,
// evaluation, synthetic scenes), defined here to the bit.
//
// Reproducibility is promised for `mocapnet train`, `eval`, `synth` and
// `track-eval` (same seed => same output), and <random>'s distributions do
// not keep it: std::normal_distribution, std::uniform_real_distribution and
// std::shuffle are free to differ between standard libraries (libstdc++ and
// libc++ draw different numbers from the same engine). So every draw of the
// offline code goes through this one generator and these formulas:
//
//   engine   PCG32 (O'Neill 2014, XSH-RR 64/32): 64-bit state, odd 64-bit
//            increment (the stream), 32 bits per Next().
//   seeding  FromSeed(s): x = s; a = SplitMix64Next(&x); b = SplitMix64Next(&x);
//            increment = (b << 1) | 1; state = 0; Next(); state += a; Next()
//            (the PCG reference seeding with SplitMix64-mixed seed words, so
//            nearby seeds give unrelated streams).
//   Uniform01  53 bits: ((Next() << 32 | Next()) >> 11) * 2^-53, in [0, 1).
//   Uniform(lo, hi)  lo + (hi - lo) * Uniform01(), in [lo, hi) up to the
//            rounding of that product.
//   Below(n)  Next() by rejection: draws until r >= 2^32 mod n, returns r % n;
//            exactly uniform in [0, n).
//   Normal()  Box-Muller, cosine branch only (two Next() per deviate, no
//            cached second value, so the state is the engine's alone):
//            u1 = (Next() + 1) 2^-32 in (0, 1], u2 = Next() 2^-32 in [0, 1),
//            sqrt(-2 ln u1) cos(2 pi u2). |z| <= 6.66.
//   Shuffle  Fisher-Yates from the back: for i = n-1 .. 1 swap v[i], v[Below(i+1)].
//
// The integer parts are exact on every platform; Uniform is IEEE arithmetic
// only; Normal also calls std::log and std::cos, which glibc and the other
// common C libraries compute to within one ulp, so normal deviates agree to
// that rounding across C libraries and to the bit on one.
//
// Thread safety: a Random is a plain value (16 bytes); one per thread or per
// independent stream, never shared without a lock.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

namespace mocapnet::offline {

// SplitMix64's output function of x + 0x9E3779B97F4A7C15 (Steele, Lea and
// Flood 2014): a bijective 64-bit mix, used to derive seeds and keys.
std::uint64_t SplitMix64(std::uint64_t x);
// SplitMix64 as a generator: returns SplitMix64(*state), then advances
// *state by 0x9E3779B97F4A7C15.
std::uint64_t SplitMix64Next(std::uint64_t* state);

class Random {
 public:
  Random() = default;  // state 0, increment 1: a valid stream, for values assigned later
  // The stream of `seed` (see seeding above).
  static Random FromSeed(std::uint64_t seed);
  // A stream restored from state() and increment() (checkpoints); the
  // increment must be odd.
  static Random FromState(std::uint64_t state, std::uint64_t increment) { return Random(state, increment); }

  std::uint64_t state() const { return state_; }
  std::uint64_t increment() const { return inc_; }

  std::uint32_t Next();
  double Uniform01();
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform01(); }
  // n >= 1.
  std::uint32_t Below(std::uint32_t n);
  double Normal();
  double Normal(double mean, double stddev) { return mean + stddev * Normal(); }

 private:
  Random(std::uint64_t state, std::uint64_t increment) : state_(state), inc_(increment) {}
  std::uint64_t state_ = 0;
  std::uint64_t inc_ = 1;
};

template <class T>
void Shuffle(std::vector<T>* v, Random* random) {
  for (std::size_t i = v->size(); i > 1; --i) {
    std::swap((*v)[i - 1], (*v)[random->Below(static_cast<std::uint32_t>(i))]);
  }
}

}  // namespace mocapnet::offline
