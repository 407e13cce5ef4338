#include "mocapnet/nsdm.h"

#include <algorithm>
#include <cmath>

namespace mocapnet {

namespace nsdm {
namespace {
using K = keypoints::Body;
constexpr int kLeftOfHip = -1;   // synthetic point at smaller u than the hip
constexpr int kRightOfHip = -2;  // synthetic point at larger u
constexpr int kSources[kPoints] = {
    K::kMidHip, K::kNeck, K::kNose, K::kRShoulder, K::kLShoulder, K::kRElbow, K::kLElbow,
    K::kRWrist, K::kLWrist, K::kRHip, K::kLHip, K::kRKnee, K::kLKnee, K::kRAnkle, K::kLAnkle,
    kLeftOfHip, kRightOfHip};
}  // namespace

int SourcePoint(int i) { return kSources[i]; }
}  // namespace nsdm

bool ComputeNsdm(const Keypoints2D& points, float* out) {
  using nsdm::kPoints;
  std::fill(out, out + nsdm::kFeatureSize, 0.0f);
  const int hip = keypoints::kMidHip, neck = keypoints::kNeck;
  if (!points.visible(hip) || !points.visible(neck)) return false;
  const float t = std::hypot(points.u(neck) - points.u(hip), points.v(neck) - points.v(hip));
  if (!(t >= nsdm::kMinTorso)) return false;

  // Coordinates in torso lengths; the 0.5 + difference form is unchanged by
  // the common division.
  float u[kPoints], v[kPoints];
  bool visible[kPoints];
  for (int i = 0; i < kPoints; ++i) {
    const int p = nsdm::SourcePoint(i);
    if (p >= 0) {
      visible[i] = points.visible(p);
      u[i] = points.u(p) / t;
      v[i] = points.v(p) / t;
    } else {
      visible[i] = true;  // the hip is visible here
      u[i] = points.u(hip) / t + (p == -1 ? -nsdm::kSyntheticOffset : nsdm::kSyntheticOffset);
      v[i] = points.v(hip) / t;
    }
  }
  float* mu = out;
  float* mv = out + nsdm::kMatrixSize;
  for (int i = 0; i < kPoints; ++i) {
    if (!visible[i]) continue;
    for (int j = 0; j < kPoints; ++j) {
      if (!visible[j]) continue;
      mu[i * kPoints + j] = 0.5f + u[i] - u[j];
      mv[i * kPoints + j] = 0.5f + v[i] - v[j];
    }
  }
  return true;
}

bool BuildNetworkInput(const Keypoints2D& points, float* out) {
  const bool ok = ComputeNsdm(points, out);
  std::copy(points.xyv.begin(), points.xyv.end(), out + nsdm::kFeatureSize);
  return ok;
}

}  // namespace mocapnet
