#include "mocapnet/nsdm.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

namespace mocapnet {
namespace {

using K = keypoints::Body;

float Entry(const std::array<float, nsdm::kInputSize>& f, int axis, int i, int j) {
  return f[axis * nsdm::kMatrixSize + i * nsdm::kPoints + j];
}

// A frontal stick figure: torso length 0.2, all NSDM points visible.
Keypoints2D Figure(float scale = 1.0f, float du = 0.0f, float dv = 0.0f) {
  Keypoints2D k;
  auto set = [&](int p, float u, float v) { k.Set(p, du + scale * u, dv + scale * v); };
  set(K::kMidHip, 0.0f, 0.0f);
  set(K::kNeck, 0.0f, -0.2f);
  set(K::kNose, 0.01f, -0.28f);
  set(K::kRShoulder, -0.06f, -0.2f);
  set(K::kLShoulder, 0.06f, -0.2f);
  set(K::kRElbow, -0.08f, -0.1f);
  set(K::kLElbow, 0.08f, -0.1f);
  set(K::kRWrist, -0.09f, 0.0f);
  set(K::kLWrist, 0.12f, -0.25f);
  set(K::kRHip, -0.04f, 0.0f);
  set(K::kLHip, 0.04f, 0.0f);
  set(K::kRKnee, -0.045f, 0.18f);
  set(K::kLKnee, 0.045f, 0.18f);
  set(K::kRAnkle, -0.05f, 0.36f);
  set(K::kLAnkle, 0.05f, 0.36f);
  return k;
}

std::array<float, nsdm::kInputSize> Features(const Keypoints2D& k, bool* ok = nullptr) {
  std::array<float, nsdm::kInputSize> f;
  const bool usable = BuildNetworkInput(k, f.data());
  if (ok) *ok = usable;
  return f;
}

TEST(Nsdm, HandComputedEntries) {
  bool ok = false;
  const auto f = Features(Figure(), &ok);
  ASSERT_TRUE(ok);
  // Point order: 0 midhip, 1 neck, 2 head, 3 rshoulder, 4 lshoulder, ...,
  // 8 lwrist, 15/16 synthetic points. Torso t = 0.2.
  EXPECT_FLOAT_EQ(Entry(f, 0, 0, 0), 0.5f);
  EXPECT_FLOAT_EQ(Entry(f, 1, 0, 1), 0.5f + (0.0f - -0.2f) / 0.2f);   // v: hip - neck = 1 torso
  EXPECT_FLOAT_EQ(Entry(f, 1, 1, 0), 0.5f - 1.0f);
  EXPECT_FLOAT_EQ(Entry(f, 0, 4, 3), 0.5f + 0.12f / 0.2f);            // u: lshoulder - rshoulder
  EXPECT_NEAR(Entry(f, 0, 8, 2), 0.5f + (0.12f - 0.01f) / 0.2f, 1e-6);  // u: lwrist - head
  EXPECT_FLOAT_EQ(Entry(f, 0, 15, 0), 0.5f - 1.0f);                   // synthetic left of hip
  EXPECT_FLOAT_EQ(Entry(f, 0, 16, 15), 0.5f + 2.0f);
  EXPECT_FLOAT_EQ(Entry(f, 1, 16, 0), 0.5f);                          // level with the hip
  // The raw part is the keypoints themselves.
  EXPECT_FLOAT_EQ(f[nsdm::kFeatureSize + 3 * K::kLWrist], 0.12f);
  EXPECT_FLOAT_EQ(f[nsdm::kFeatureSize + 3 * K::kLWrist + 2], 1.0f);
}

TEST(Nsdm, OccludedJointsGiveZeroRowsAndColumns) {
  Keypoints2D k = Figure();
  k.Hide(K::kLElbow);  // NSDM point 6
  const auto f = Features(k);
  for (int axis = 0; axis < 2; ++axis) {
    for (int j = 0; j < nsdm::kPoints; ++j) {
      EXPECT_EQ(Entry(f, axis, 6, j), 0.0f);
      EXPECT_EQ(Entry(f, axis, j, 6), 0.0f);
    }
  }
  EXPECT_FLOAT_EQ(Entry(f, 0, 5, 5), 0.5f);
  EXPECT_EQ(f[nsdm::kFeatureSize + 3 * K::kLElbow + 2], 0.0f);
}

TEST(Nsdm, TranslationInvariant) {
  const auto a = Features(Figure());
  const auto b = Features(Figure(1.0f, 0.31f, -0.17f));
  for (int i = 0; i < nsdm::kFeatureSize; ++i) EXPECT_NEAR(a[i], b[i], 2e-5) << i;
}

TEST(Nsdm, SameWhenDrawnTwiceAsLarge) {
  const auto a = Features(Figure());
  const auto b = Features(Figure(2.0f));
  for (int i = 0; i < nsdm::kFeatureSize; ++i) EXPECT_NEAR(a[i], b[i], 1e-5) << i;
  // Scale changes the raw part, which carries position and size.
  EXPECT_NE(a[nsdm::kFeatureSize + 3 * K::kLWrist], b[nsdm::kFeatureSize + 3 * K::kLWrist]);
}

TEST(Nsdm, NoTorsoMeansNotUsable) {
  Keypoints2D k = Figure();
  k.Hide(K::kNeck);
  bool ok = true;
  const auto f = Features(k, &ok);
  EXPECT_FALSE(ok);
  for (int i = 0; i < nsdm::kFeatureSize; ++i) ASSERT_EQ(f[i], 0.0f);
  Keypoints2D collapsed = Figure(0.0f);
  Features(collapsed, &ok);
  EXPECT_FALSE(ok);
}

TEST(Nsdm, EveryValueIsFinite) {
  const auto f = Features(Figure(1e-3f));
  for (float v : f) EXPECT_TRUE(std::isfinite(v));
}

}  // namespace
}  // namespace mocapnet
