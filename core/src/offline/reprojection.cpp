#include "mocapnet/offline/reprojection.h"

#include <Eigen/Geometry>
#include <vector>

#include "mocapnet/kinematics.h"

namespace mocapnet {

namespace {

// A point closer than this to the camera plane has no usable projection (mm).
constexpr double kMinDepthMm = 1.0;
constexpr double kMinTorsoPixels = 1.0;

int GroupOf(int p) {
  using namespace keypoints;
  switch (p) {
    case kNeck: case kRShoulder: case kLShoulder: case kMidHip: case kRHip: case kLHip: return kReprojectTorso;
    case kRElbow: case kLElbow: return kReprojectElbows;
    case kRWrist: case kLWrist: return kReprojectHands;
    case kRKnee: case kLKnee: return kReprojectKnees;
    case kRAnkle: case kLAnkle: return kReprojectFeet;
    default: return -1;
  }
}

Eigen::Vector2d Pixel(const Keypoints2D& points, const Camera& camera, int p) {
  return {points.u(p) * camera.fx + camera.cx, points.v(p) * camera.fy + camera.cy};
}

}  // namespace

std::string_view ReprojectionGroupName(int group) {
  static constexpr std::string_view kNames[] = {"torso", "elbows", "hands", "knees", "feet", "all", "body", "fingers"};
  return group >= 0 && group < kReprojectionGroups ? kNames[group] : "?";
}

bool MeasureReprojection(const double* canonical_row, const Keypoints2D& points, const Camera& camera,
                         Reprojection* out) {
  using namespace keypoints;
  if (!points.visible(kNeck) || !points.visible(kMidHip)) return false;
  const double torso = (Pixel(points, camera, kNeck) - Pixel(points, camera, kMidHip)).norm();
  if (!(torso > kMinTorsoPixels)) return false;
  JointTransforms t;
  ForwardKinematics(CanonicalArmature(), canonical_row, &t);
  const auto world = ObservablePoints(t);
  std::vector<int> visible;
  for (int p = 0; p < kPointCount; ++p) {
    if (points.visible(p)) visible.push_back(p);
  }
  if (visible.size() < 3) return false;
  Eigen::Matrix2Xd projected(2, visible.size()), seen(2, visible.size());
  for (size_t i = 0; i < visible.size(); ++i) {
    const Eigen::Vector3d c = WorldToCamera(world[visible[i]]);
    if (!(c.z() > kMinDepthMm)) return false;
    projected.col(i) = camera.Project(c);
    seen.col(i) = Pixel(points, camera, visible[i]);
  }
  // The similarity (2D, with scale) that maps the projection onto the
  // keypoints, over the body points: the 16 points of a visible hand sit
  // close together and would otherwise outweigh the body.
  size_t body = 0;
  while (body < visible.size() && visible[body] < kBodyPoints) ++body;
  if (body < 3) return false;
  const Eigen::Matrix3d fit = Eigen::umeyama(projected.leftCols(body), seen.leftCols(body), true);
  const Eigen::Matrix2Xd fitted = (fit.topLeftCorner<2, 2>() * projected).colwise() + fit.topRightCorner<2, 1>();
  Reprojection r;
  for (size_t i = 0; i < visible.size(); ++i) {
    const int p = visible[i];
    const double raw = (projected.col(i) - seen.col(i)).norm() / torso;
    const double after = (fitted.col(i) - seen.col(i)).norm() / torso;
    r.point_raw[p] = raw;
    r.point_fitted[p] = after;
    r.point_dx[p] = (projected(0, i) - seen(0, i)) / torso;
    r.point_dy[p] = (projected(1, i) - seen(1, i)) / torso;
    r.point_count[p] = 1;
    const bool wrist = p == kLeftHandFirst || p == kRightHandFirst;
    const int part = p < kBodyPoints ? kReprojectBody : wrist ? -1 : kReprojectFingers;
    for (int g : {GroupOf(p), static_cast<int>(kReprojectAll), part}) {
      if (g < 0) continue;
      r.raw[g] += raw;
      r.fitted[g] += after;
      ++r.count[g];
    }
  }
  for (int g = 0; g < kReprojectionGroups; ++g) {
    if (r.count[g] == 0) continue;
    r.raw[g] /= r.count[g];
    r.fitted[g] /= r.count[g];
  }
  *out = r;
  return true;
}

void ReprojectionMean::Add(const Reprojection& frame) {
  ++frames_;
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    if (frame.point_count[p] == 0) continue;
    sum_.point_raw[p] += frame.point_raw[p];
    sum_.point_fitted[p] += frame.point_fitted[p];
    sum_.point_dx[p] += frame.point_dx[p];
    sum_.point_dy[p] += frame.point_dy[p];
    ++sum_.point_count[p];
  }
  for (int g = 0; g < kReprojectionGroups; ++g) {
    if (frame.count[g] == 0) continue;
    sum_.raw[g] += frame.raw[g];
    sum_.fitted[g] += frame.fitted[g];
    ++sum_.count[g];
  }
}

Reprojection ReprojectionMean::Mean() const {
  Reprojection m = sum_;
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    if (m.point_count[p] == 0) continue;
    for (auto* v : {&m.point_raw, &m.point_fitted, &m.point_dx, &m.point_dy}) (*v)[p] /= m.point_count[p];
  }
  for (int g = 0; g < kReprojectionGroups; ++g) {
    if (m.count[g] == 0) continue;
    m.raw[g] /= m.count[g];
    m.fitted[g] /= m.count[g];
  }
  return m;
}

}  // namespace mocapnet
