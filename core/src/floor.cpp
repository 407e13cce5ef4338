#include "mocapnet/floor.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "mocapnet/kinematics.h"

namespace mocapnet {

namespace {

constexpr double kRadians = M_PI / 180.0, kDegrees = 180.0 / M_PI;
constexpr int kFloorRounds = 4, kReweightRounds = 5;
constexpr double kFloorPercentile = 0.1;  // first guess of the floor: this share of sole heights lies below it
constexpr double kReach = 0.999;          // of the leg's length, the farthest an ankle is pulled

struct Legs {
  int hip, neck, ankle[2], toe[2], buttock[2], thigh[2], shin[2];
};

const Legs& CanonicalLegs() {
  static const Legs legs = [] {
    const Armature& a = CanonicalArmature();
    Legs l;
    l.hip = a.FindJoint("hip");
    l.neck = a.FindJoint("neck");
    const char* side[2] = {"l", "r"};
    for (int f = 0; f < 2; ++f) {
      const std::string s = side[f];
      l.ankle[f] = a.FindJoint(s + "Foot");
      l.toe[f] = a.FindJoint(s + "Foot/End");
      l.buttock[f] = a.FindJoint(s + "Buttock");
      l.thigh[f] = a.FindJoint(s + "Thigh");
      l.shin[f] = a.FindJoint(s + "Shin");
    }
    return l;
  }();
  return legs;
}

int RootChannel(ChannelType type) { return CanonicalArmature().FindChannel(0, type); }

Eigen::Vector3d RootPosition(const double* row) {
  return {row[RootChannel(ChannelType::kXposition)], row[RootChannel(ChannelType::kYposition)],
          row[RootChannel(ChannelType::kZposition)]};
}
void SetRootPosition(const Eigen::Vector3d& p, double* row) {
  row[RootChannel(ChannelType::kXposition)] = p.x();
  row[RootChannel(ChannelType::kYposition)] = p.y();
  row[RootChannel(ChannelType::kZposition)] = p.z();
}

double Wrap(double degrees) {
  double d = std::fmod(degrees, 360.0);
  if (d <= -180.0) d += 360.0;
  if (d > 180.0) d -= 360.0;
  return d;
}

// SetLocalRotation, choosing of the two Euler triples of `r` the one nearer
// the joint's current channels, so channels do not jump by 180 degrees
// between frames whose rotations are close.
void SetRotationNear(int joint, const Eigen::Matrix3d& r, double* row) {
  const Armature& a = CanonicalArmature();
  int channel[3], found = 0;
  for (int k = 0; k < a.channel_counts[joint] && found < 3; ++k) {
    if (IsRotation(a.channel_types[a.first_channel[joint] + k])) channel[found++] = a.first_channel[joint] + k;
  }
  const double before[3] = {row[channel[0]], row[channel[1]], row[channel[2]]};
  if (!SetLocalRotation(a, joint, r, row)) return;
  const double one[3] = {row[channel[0]], row[channel[1]], row[channel[2]]};
  const double other[3] = {Wrap(one[0] + 180.0), Wrap(180.0 - one[1]), Wrap(one[2] + 180.0)};
  double d_one = 0, d_other = 0;
  for (int k = 0; k < 3; ++k) {
    d_one += std::fabs(Wrap(one[k] - before[k]));
    d_other += std::fabs(Wrap(other[k] - before[k]));
  }
  if (d_other < d_one) {
    for (int k = 0; k < 3; ++k) row[channel[k]] = other[k];
  }
}

// Positions of the joints the floor needs, per frame.
struct Points {
  std::vector<Eigen::Vector3d> hip, neck, ankle[2], toe[2];
};

Points Measure(const Motion& motion) {
  const Legs& l = CanonicalLegs();
  Points p;
  JointTransforms t;
  for (int r = 0; r < motion.frame_count(); ++r) {
    ForwardKinematics(motion.armature, motion.frames.row(r).data(), &t);
    p.hip.push_back(t.positions[l.hip]);
    p.neck.push_back(t.positions[l.neck]);
    for (int f = 0; f < 2; ++f) {
      p.ankle[f].push_back(t.positions[l.ankle[f]]);
      p.toe[f].push_back(t.positions[l.toe[f]]);
    }
  }
  return p;
}

Eigen::Vector3d Sole(const Points& p, int foot, int frame, const Eigen::Vector3d& up) {
  const Eigen::Vector3d& a = p.ankle[foot][frame];
  const Eigen::Vector3d& t = p.toe[foot][frame];
  return up.dot(a) <= up.dot(t) ? a : t;
}

FootTrack Track(const Points& p, const Eigen::Vector3d& up, double floor_level, double fps) {
  const int n = static_cast<int>(p.hip.size());
  FootTrack track;
  track.height_mm.resize(n);
  track.speed_mm_per_s.resize(n);
  for (int t = 0; t < n; ++t) {
    for (int f = 0; f < 2; ++f) {
      track.height_mm[t][f] = up.dot(Sole(p, f, t, up)) - floor_level;
      const int before = std::max(0, t - 1), after = std::min(n - 1, t + 1);
      Eigen::Vector3d step = p.ankle[f][after] - p.ankle[f][before];
      step -= up.dot(step) * up;  // horizontal only
      track.speed_mm_per_s[t][f] = after > before ? step.norm() * fps / (after - before) : 0.0;
    }
  }
  return track;
}

Eigen::Vector3d BodyUp(const Points& p) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (size_t t = 0; t < p.hip.size(); ++t) {
    const Eigen::Vector3d spine = p.neck[t] - p.hip[t];
    if (spine.norm() > 1e-6) sum += spine.normalized();
  }
  return sum.norm() > 1e-9 ? Eigen::Vector3d(sum.normalized()) : Eigen::Vector3d::UnitY();
}

double Percentile(std::vector<double> v, double share) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(share * v.size()));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

// The plane n . p = c through `soles` (robust, n held near `prior`), from
// the starting normal `up`; returns false when the system is singular.
bool FitPlane(const std::vector<Eigen::Vector3d>& soles, const Eigen::Vector3d& prior, Eigen::Vector3d* up,
              double* level) {
  Eigen::Vector3d n = *up;
  double c = *level;
  std::vector<double> w(soles.size(), 1.0);
  for (int round = 0; round < kReweightRounds; ++round) {
    // Tangent directions of n; the normal is n + a e1 + b e2 to first order.
    const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    double total = 0;
    for (size_t i = 0; i < soles.size(); ++i) {
      const Eigen::Vector3d j(e1.dot(soles[i]), e2.dot(soles[i]), -1.0);
      A += w[i] * j * j.transpose();
      rhs -= w[i] * j * n.dot(soles[i]);
      total += w[i];
    }
    const double mu = total * kFloorPriorSpreadMm * kFloorPriorSpreadMm;
    A(0, 0) += mu;
    A(1, 1) += mu;
    rhs(0) += mu * e1.dot(prior);
    rhs(1) += mu * e2.dot(prior);
    const Eigen::Vector3d x = A.ldlt().solve(rhs);
    if (!x.allFinite()) return false;
    const Eigen::Vector3d raw = n + x(0) * e1 + x(1) * e2;
    n = raw.normalized();
    c = x(2) / raw.norm();
    // A foot can rise above the floor but not sink into it: points above
    // the plane (a foot not quite planted) lose weight sooner than below.
    for (size_t i = 0; i < soles.size(); ++i) {
      const double r = n.dot(soles[i]) - c, scale = r > 0 ? kFloorHuberAboveMm : kFloorHuberMm;
      w[i] = std::fabs(r) <= scale ? 1.0 : scale / std::fabs(r);
    }
  }
  if (!n.allFinite() || !std::isfinite(c)) return false;
  *up = n;
  *level = c;
  return true;
}

// The rest armature's hip height above its lowest sole: where the T-pose stands.
double RestHipHeight() {
  const Legs& l = CanonicalLegs();
  std::vector<double> zero(canonical::kChannelCount, 0.0);
  JointTransforms t;
  ForwardKinematics(CanonicalArmature(), zero.data(), &t);
  double lowest = 0;
  for (int f = 0; f < 2; ++f) lowest = std::min({lowest, t.positions[l.ankle[f]].y(), t.positions[l.toe[f]].y()});
  return t.positions[l.hip].y() - lowest;
}

// Per frame, how strongly the foot is held (0..1) and where, from its contacts.
struct Lock {
  std::vector<double> weight;
  std::vector<Eigen::Vector3d> target;
};

Lock PlanLock(const Points& p, int foot, const std::vector<std::array<bool, 2>>& contacts) {
  const int n = static_cast<int>(contacts.size());
  Lock lock{std::vector<double>(n, 0.0), std::vector<Eigen::Vector3d>(n, Eigen::Vector3d::Zero())};
  const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  for (int s = 0; s < n;) {
    if (!contacts[s][foot]) {
      ++s;
      continue;
    }
    int e = s;
    while (e + 1 < n && contacts[e + 1][foot]) ++e;
    Eigen::Vector3d anchor = Eigen::Vector3d::Zero();
    double above_sole = 0;
    for (int t = s; t <= e; ++t) {
      anchor += p.ankle[foot][t];
      above_sole += p.ankle[foot][t].y() - Sole(p, foot, t, up).y();
    }
    anchor /= (e - s + 1);
    anchor.y() = above_sole / (e - s + 1);  // the sole on the floor
    // Ramps inside the contact, where the foot is already slow: pulling a
    // swinging foot toward where it will land (or was) would speed it up.
    for (int t = s; t <= e; ++t) {
      lock.weight[t] = std::min({1.0, static_cast<double>(t - s + 1) / kLockBlendFrames,
                                 static_cast<double>(e - t + 1) / kLockBlendFrames});
      lock.target[t] = anchor;
    }
    s = e + 1;
  }
  return lock;
}

// Moves the ankle of `foot` to `target` by two-bone inverse kinematics on
// thigh and shin, the foot keeping its world orientation.
void ReachWithLeg(const JointTransforms& t, int foot, const Eigen::Vector3d& target, double* row) {
  const Legs& l = CanonicalLegs();
  const int jp = l.buttock[foot], jt = l.thigh[foot], js = l.shin[foot], jf = l.ankle[foot];
  const Eigen::Vector3d A = t.positions[jt], B = t.positions[js], C = t.positions[jf];
  const double l1 = (B - A).norm(), l2 = (C - B).norm();
  if (l1 < 1e-6 || l2 < 1e-6) return;
  const double d = std::clamp((target - A).norm(), std::fabs(l1 - l2) + 1e-3, kReach * (l1 + l2));
  const Eigen::Vector3d u = A - B, v = C - B;
  const double current = std::acos(std::clamp(u.dot(v) / (l1 * l2), -1.0, 1.0));
  const double wanted = std::acos(std::clamp((l1 * l1 + l2 * l2 - d * d) / (2 * l1 * l2), -1.0, 1.0));
  Eigen::Vector3d axis = u.cross(v);
  // A straight leg has no bend plane: bend about the thigh's own side axis.
  axis = axis.norm() > 1e-6 * l1 * l2 ? Eigen::Vector3d(axis.normalized()) : Eigen::Vector3d(t.rotations[jt].col(0));
  const Eigen::Matrix3d knee = Eigen::AngleAxisd(wanted - current, axis).toRotationMatrix();
  const Eigen::Vector3d reached = B + knee * v;
  const Eigen::Matrix3d swing = Eigen::Quaterniond::FromTwoVectors(reached - A, target - A).toRotationMatrix();
  const Eigen::Matrix3d thigh = swing * t.rotations[jt], shin = swing * knee * t.rotations[js];
  SetRotationNear(jt, t.rotations[jp].transpose() * thigh, row);
  SetRotationNear(js, thigh.transpose() * shin, row);
  SetRotationNear(jf, shin.transpose() * t.rotations[jf], row);
}

// How far the root must go down (along -Y) for the hip joint at `a` to be
// within `reach` of `target`; 0 if it is.
double Drop(const Eigen::Vector3d& a, const Eigen::Vector3d& target, double reach) {
  const Eigen::Vector3d d = target - a;
  if (d.norm() <= reach) return 0.0;
  const double horizontal2 = d.x() * d.x() + d.z() * d.z();
  if (horizontal2 >= reach * reach) return 0.0;  // out of reach sideways: lowering does not help
  // (d.y + drop)^2 + horizontal2 = reach^2, with d.y < 0 (target below) and drop > 0 lifting it.
  const double vertical = std::sqrt(reach * reach - horizontal2);
  return std::max(0.0, -d.y() - vertical);
}

}  // namespace

Eigen::Matrix3d UprightRotation(const CameraMount& m) {
  return AxisRotation(ChannelType::kXrotation, m.pitch_degrees) * AxisRotation(ChannelType::kZrotation, m.roll_degrees);
}

CameraMount MountFromUp(const Eigen::Vector3d& up) {
  const Eigen::Vector3d u = up.normalized();
  // R^T (0, 1, 0) = (sin roll cos pitch, cos roll cos pitch, -sin pitch).
  CameraMount m;
  m.pitch_degrees = std::asin(std::clamp(-u.z(), -1.0, 1.0)) * kDegrees;
  m.roll_degrees = std::atan2(u.x(), u.y()) * kDegrees;
  return m;
}

Status ValidateCameraMount(const CameraMount& m) {
  const auto check = [](const char* name, double v, double lo, double hi, const char* unit) -> Status {
    if (!std::isfinite(v) || v < lo || v > hi) {
      char text[160];
      std::snprintf(text, sizeof text, "%s must be in [%g, %g] %s, got %g", name, lo, hi, unit, v);
      return Status::InvalidArgument(text);
    }
    return Status::Ok();
  };
  MOCAPNET_RETURN_IF_ERROR(check("camera pitch", m.pitch_degrees, -89, 89, "degrees"));
  MOCAPNET_RETURN_IF_ERROR(check("camera roll", m.roll_degrees, -89, 89, "degrees"));
  return check("camera height", m.height_mm, 0, 100000, "mm");
}

std::vector<std::array<bool, 2>> DetectContacts(const FootTrack& track) {
  const int n = static_cast<int>(track.height_mm.size());
  std::vector<std::array<bool, 2>> contact(n, {false, false});
  for (int f = 0; f < 2; ++f) {
    bool in = false;
    for (int t = 0; t < n; ++t) {
      const double h = track.height_mm[t][f], v = track.speed_mm_per_s[t][f];
      in = in ? !(h > kReleaseHeightMm || v > kReleaseSpeedMmPerSecond) : (h < kContactHeightMm && v < kContactSpeedMmPerSecond);
      contact[t][f] = in;
    }
    for (int s = 0; s < n;) {  // drop contacts too short to be steps
      if (!contact[s][f]) {
        ++s;
        continue;
      }
      int e = s;
      while (e < n && contact[e][f]) ++e;
      if (e - s < kMinContactFrames) {
        for (int t = s; t < e; ++t) contact[t][f] = false;
      }
      s = e;
    }
  }
  return contact;
}

FootTrack TrackFeet(const Motion& motion, const Eigen::Vector3d& up, double floor_level, double fps) {
  return Track(Measure(motion), up.normalized(), floor_level, fps);
}

FloorEstimate EstimateFloor(const Motion& motion, double fps) {
  FloorEstimate estimate;
  if (motion.frame_count() == 0) return estimate;
  const Points p = Measure(motion);
  const int n = motion.frame_count();
  const Eigen::Vector3d body = BodyUp(p);
  Eigen::Vector3d up = body;
  const auto lowest_soles = [&](const Eigen::Vector3d& u) {
    std::vector<double> heights;
    for (int t = 0; t < n; ++t) {
      for (int f = 0; f < 2; ++f) heights.push_back(u.dot(Sole(p, f, t, u)));
    }
    return Percentile(heights, kFloorPercentile);
  };
  double level = lowest_soles(up);
  for (int round = 0; round < kFloorRounds; ++round) {
    const std::vector<std::array<bool, 2>> contacts = DetectContacts(Track(p, up, level, fps));
    std::vector<Eigen::Vector3d> soles;
    for (int t = 0; t < n; ++t) {
      for (int f = 0; f < 2; ++f) {
        if (contacts[t][f]) soles.push_back(Sole(p, f, t, up));
      }
    }
    if (soles.size() < 2 * kMinContactFrames) break;
    Eigen::Vector3d fitted = up;
    double fitted_level = level;
    if (!FitPlane(soles, body, &fitted, &fitted_level)) break;
    up = fitted;
    level = fitted_level;
    estimate.contact_frames = static_cast<int>(soles.size());
  }
  estimate.up = up;
  estimate.mount = MountFromUp(up);
  estimate.mount.height_mm = -level;  // the camera, at the origin, is this far above the plane
  return estimate;
}

Motion ToUpright(const Motion& motion, const FloorEstimate& floor, const double* origin_row) {
  Motion out = motion;
  if (out.frame_count() == 0) return out;
  const Eigen::Matrix3d r = UprightRotation(floor.mount);
  const Eigen::Vector3d lift(0, floor.mount.height_mm, 0);
  Eigen::Vector3d shift = r * RootPosition(origin_row ? origin_row : out.frames.row(0).data());
  shift.y() = 0;
  for (int row = 0; row < out.frame_count(); ++row) {
    double* channels = out.frames.row(row).data();
    const Eigen::Vector3d root = r * RootPosition(channels) + lift;
    SetRootPosition(root - shift, channels);
    SetRotationNear(0, r * LocalRotation(out.armature, 0, channels), channels);
  }
  return out;
}

Motion ToCameraFrame(const Motion& upright, const CameraMount& mount) {
  Motion out = upright;
  const Eigen::Matrix3d r = UprightRotation(mount).transpose();
  const Eigen::Vector3d lift(0, mount.height_mm, 0);
  for (int row = 0; row < out.frame_count(); ++row) {
    double* channels = out.frames.row(row).data();
    SetRootPosition(r * (RootPosition(channels) - lift), channels);
    SetRotationNear(0, r * LocalRotation(out.armature, 0, channels), channels);
  }
  return out;
}

std::vector<std::array<bool, 2>> LockFeet(Motion* upright, double fps) {
  const Points p = Measure(*upright);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  const std::vector<std::array<bool, 2>> contacts = DetectContacts(Track(p, up, 0.0, fps));
  const Lock locks[2] = {PlanLock(p, 0, contacts), PlanLock(p, 1, contacts)};
  const Legs& l = CanonicalLegs();
  const int n = upright->frame_count();
  JointTransforms t;
  // How far each row's root must go down for its locked ankles to be in
  // reach, then spread over the neighbouring rows (ramps of kLockBlendFrames)
  // so the body never drops in one frame.
  std::vector<double> drop(n, 0.0);
  for (int row = 0; row < n; ++row) {
    if (locks[0].weight[row] == 0 && locks[1].weight[row] == 0) continue;
    ForwardKinematics(upright->armature, upright->frames.row(row).data(), &t);
    for (int f = 0; f < 2; ++f) {
      const double w = locks[f].weight[row];
      if (w == 0) continue;
      const Eigen::Vector3d target = w * locks[f].target[row] + (1 - w) * t.positions[l.ankle[f]];
      const double reach = kReach * ((t.positions[l.shin[f]] - t.positions[l.thigh[f]]).norm() +
                                     (t.positions[l.ankle[f]] - t.positions[l.shin[f]]).norm());
      drop[row] = std::max(drop[row], Drop(t.positions[l.thigh[f]], target, reach));
    }
  }
  std::vector<double> spread(n, 0.0);
  for (int row = 0; row < n; ++row) {
    for (int k = -kLockBlendFrames; k <= kLockBlendFrames; ++k) {
      const int at = row + k;
      if (at < 0 || at >= n) continue;
      spread[row] = std::max(spread[row], drop[at] * (1.0 - std::abs(k) / (kLockBlendFrames + 1.0)));
    }
  }
  for (int row = 0; row < n; ++row) {
    double* channels = upright->frames.row(row).data();
    if (spread[row] > 0) SetRootPosition(RootPosition(channels) - Eigen::Vector3d(0, spread[row], 0), channels);
    if (locks[0].weight[row] == 0 && locks[1].weight[row] == 0) continue;
    ForwardKinematics(upright->armature, channels, &t);
    for (int f = 0; f < 2; ++f) {
      const double w = locks[f].weight[row];
      if (w > 0) ReachWithLeg(t, f, w * locks[f].target[row] + (1 - w) * t.positions[l.ankle[f]], channels);
    }
  }
  return contacts;
}

Motion StandOnFloor(const Motion& motion, double fps, FloorEstimate* estimate) {
  if (motion.frame_count() < 2) return motion;
  Motion frames = motion;
  frames.frames = motion.frames.bottomRows(motion.frame_count() - 1);
  const FloorEstimate floor = EstimateFloor(frames, fps);
  if (estimate) *estimate = floor;
  Motion upright = ToUpright(frames, floor);
  LockFeet(&upright, fps);
  Motion out = motion;
  out.frames.bottomRows(upright.frame_count()) = upright.frames;
  out.frames.row(0).setZero();
  SetRootPosition({0, RestHipHeight(), 0}, out.frames.row(0).data());
  return out;
}

std::string DescribeFloor(const FloorEstimate& floor) {
  char text[200];
  std::snprintf(text, sizeof text, "floor: pitch %.1f deg, roll %.1f deg, camera %.0f mm above it (%d contact foot-frames)",
                floor.mount.pitch_degrees, floor.mount.roll_degrees, floor.mount.height_mm, floor.contact_frames);
  return text;
}

}  // namespace mocapnet
