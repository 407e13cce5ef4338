#include "mocapnet/offline/random.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

namespace mocapnet::offline {
namespace {

TEST(RandomTest, SplitMix64MatchesTheReferenceSequence) {
  // The first outputs of the reference splitmix64.c seeded with 0.
  std::uint64_t state = 0;
  EXPECT_EQ(SplitMix64Next(&state), 0xE220A8397B1DCDAFull);
  EXPECT_EQ(SplitMix64Next(&state), 0x6E789E6AA1B965F4ull);
  EXPECT_EQ(SplitMix64Next(&state), 0x06C45D188009454Full);
  EXPECT_EQ(SplitMix64(0), 0xE220A8397B1DCDAFull);
}

TEST(RandomTest, Pcg32MatchesTheReferenceGenerator) {
  // pcg32-demo of the PCG reference (pcg32_srandom(42, 54)): state and
  // increment as its seeding leaves them, then its first outputs.
  Random r = Random::FromState(0, (54u << 1) | 1u);
  r.Next();
  r = Random::FromState(r.state() + 42u, r.increment());
  r.Next();
  const std::uint32_t expected[] = {0xa15c02b7, 0x7b47f409, 0xba1d3330, 0x83d2f293, 0xbfa4784b, 0xcbed606e};
  for (std::uint32_t e : expected) EXPECT_EQ(r.Next(), e);
}

TEST(RandomTest, SameSeedSameStreamAndRestoredStateContinuesIt) {
  Random a = Random::FromSeed(7), b = Random::FromSeed(7);
  for (int i = 0; i < 100; ++i) ASSERT_EQ(a.Next(), b.Next());
  Random restored = Random::FromState(a.state(), a.increment());
  for (int i = 0; i < 10; ++i) EXPECT_EQ(a.Normal(), restored.Normal());
  EXPECT_NE(Random::FromSeed(7).Next(), Random::FromSeed(8).Next());
}

TEST(RandomTest, UniformStaysInItsRangeWithTheRightMoments) {
  Random r = Random::FromSeed(1);
  const int n = 200000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = r.Uniform(-2.0, 3.0);
    ASSERT_GE(u, -2.0);
    ASSERT_LT(u, 3.0);
    sum += u;
    sum2 += u * u;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.5, 0.02);
  EXPECT_NEAR(var, 25.0 / 12.0, 0.02);
}

TEST(RandomTest, NormalHasZeroMeanUnitVarianceAndNoSkew) {
  Random r = Random::FromSeed(2);
  const int n = 200000;
  double sum = 0, sum2 = 0, sum3 = 0;
  for (int i = 0; i < n; ++i) {
    const double z = r.Normal();
    ASSERT_TRUE(std::isfinite(z));
    ASSERT_LE(std::abs(z), 6.67);
    sum += z;
    sum2 += z * z;
    sum3 += z * z * z;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n, 1.0, 0.01);
  EXPECT_NEAR(sum3 / n, 0.0, 0.03);
  Random s = Random::FromSeed(2), t = Random::FromSeed(2);
  EXPECT_DOUBLE_EQ(s.Normal(10.0, 3.0), 10.0 + 3.0 * t.Normal());
}

TEST(RandomTest, BelowIsUniformOverItsRange) {
  Random r = Random::FromSeed(3);
  std::vector<int> counts(7, 0);
  const int n = 70000;
  for (int i = 0; i < n; ++i) {
    const std::uint32_t k = r.Below(7);
    ASSERT_LT(k, 7u);
    ++counts[k];
  }
  for (int c : counts) EXPECT_NEAR(c, n / 7, 400);
  EXPECT_EQ(r.Below(1), 0u);
}

TEST(RandomTest, ShuffleIsAPermutationFixedByTheSeed) {
  std::vector<int> a(50), b;
  std::iota(a.begin(), a.end(), 0);
  b = a;
  Random ra = Random::FromSeed(4), rb = Random::FromSeed(4);
  Shuffle(&a, &ra);
  Shuffle(&b, &rb);
  EXPECT_EQ(a, b);
  std::vector<int> sorted = a;
  std::sort(sorted.begin(), sorted.end());
  std::vector<int> identity(50);
  std::iota(identity.begin(), identity.end(), 0);
  EXPECT_EQ(sorted, identity);
  EXPECT_NE(a, identity);
}

}  // namespace
}  // namespace mocapnet::offline
