// NSDM features (Normalized Signed Distance Matrices, paper section 3) and
// the network input vector built from them.
//
// 17 points: midhip, neck, head (the nose), rshoulder, lshoulder, relbow,
// lelbow, rwrist, lwrist, rhip, lhip, rknee, lknee, rankle, lankle, and two
// synthetic points left and right of the midhip. For c in {u, v}:
//
//   NSDM^c(i, j) = 0.5 + (c_i - c_j) / t   when points i and j are visible,
//                  0                        otherwise,
//
// where t = |neck - midhip| is the torso length in normalized coordinates.
// Dividing by t (rather than the paper's normalized image width) makes the
// matrices independent of the person's size in the image: the same pose drawn
// twice as large gives the same NSDM. The synthetic points sit at
// midhip -/+ (kSyntheticOffset * t, 0): the paper places them at -/+0.3 of the
// normalized width; measuring the offset in torso lengths keeps the
// scale-invariance above (0.3 of the width is one torso length for a person
// whose torso spans 0.3 of the frame). They are visible when midhip is.
//
// The network input (kInputSize floats) is NSDM^u (17 x 17, row-major), then
// NSDM^v, then the 171 raw (u, v, visibility) values of Keypoints2D.
//
// A frame whose neck or midhip is not visible (or whose torso length is
// below kMinTorso) has no measurable torso: BuildNetworkInput then returns
// false and writes zeros for the NSDM part; such a frame cannot be estimated.
//
// Thread safety: pure functions, no allocation.
#pragma once

#include "mocapnet/keypoints.h"

namespace mocapnet {

namespace nsdm {
inline constexpr int kPoints = 17;
inline constexpr int kMatrixSize = kPoints * kPoints;                    // 289
inline constexpr int kFeatureSize = 2 * kMatrixSize;                     // 578
inline constexpr int kInputSize = kFeatureSize + keypoints::kInputSize;  // 749
inline constexpr float kSyntheticOffset = 1.0f;  // torso lengths
inline constexpr float kMinTorso = 1e-4f;        // normalized units

// The internal point index of NSDM point i (-1, -2 for the synthetic
// points left and right of the hip).
int SourcePoint(int i);
}  // namespace nsdm

// Writes NSDM^u then NSDM^v (kFeatureSize floats). Returns false, with all
// zeros written, when the torso is not measurable.
bool ComputeNsdm(const Keypoints2D& points, float* out);

// Writes the whole network input (nsdm::kInputSize floats). Returns false
// when the torso is not measurable (see above).
bool BuildNetworkInput(const Keypoints2D& points, float* out);

}  // namespace mocapnet
