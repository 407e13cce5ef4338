#include "mocapnet/refine.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <tuple>
#include <utility>

#include "mocapnet/kinematics.h"
#include "mocapnet/observable_points.h"

namespace mocapnet {

namespace {

constexpr int kRoot = 0;  // the hip: three position channels, then its rotation
constexpr int kMaxLinks = 12;   // joints in the longest chain (a finger end site's: 10)
constexpr int kMaxBlocks = 9;   // parameter blocks of a point's cost: the root position and up to 8 rotations (a finger's)
constexpr double kUnboundedSpanDegrees = 350;
constexpr double kMinDepthMm = 1;  // a point this close to the camera plane cannot be projected
constexpr double kRadians = M_PI / 180.0;

// (-180, 180].
double Wrap(double degrees) {
  const double r = std::remainder(degrees, 360.0);
  return r == -180.0 ? 180.0 : r;
}

// Index of joint j's first rotation channel (canonical joints' three rotation channels are consecutive).
int FirstRotationChannel(int joint) {
  const Armature& a = CanonicalArmature();
  const int first = a.first_channel[joint];
  for (int k = 0; k < a.channel_counts[joint]; ++k) {
    if (IsRotation(a.channel_types[first + k])) return first + k;
  }
  return -1;
}

// ------------------------------------------------------------------ chains

// One joint of a point's kinematic chain.
struct Link {
  int joint;
  int parent;  // index in the chain, -1 for the root
  int block;   // this joint's rotation block among the cost's blocks (block 0 is the root position), -1: fixed
  std::array<ChannelType, 3> axes{};  // its rotation channels, in file order
  int segment = -1;  // the proportion segment its offset belongs to (proportions.h), -1: none
};

// What one observable point depends on.
struct PointChain {
  std::vector<Link> links;  // parents before children
  int terminal = -1, other = -1;  // chain indices of ObservablePointSource joint and other
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<int> block_joints;  // joint of each rotation block, in block order (block b + 1)
};

}  // namespace

struct Refiner::Chains {
  std::array<PointChain, keypoints::kPointCount> points;
  std::vector<int> joints;  // joints with at least one refined rotation channel, ascending
};

namespace {

bool IsRefinedJoint(const ChannelLimits& limits, int joint) {
  if (joint == kRoot) return true;  // the root's rotation is always refined (drawn freely in training)
  const int first = FirstRotationChannel(joint);
  if (first < 0) return false;
  for (int k = 0; k < 3; ++k) {
    if (limits.Refined(first + k)) return true;
  }
  return false;
}

PointChain BuildChain(const ObservablePointSource& source, const std::vector<bool>& refined_joint) {
  const Armature& a = CanonicalArmature();
  std::vector<bool> in(a.joint_count(), false);
  for (int end : {source.joint, source.other}) {
    for (int j = end; j >= 0; j = a.parents[j]) in[j] = true;
  }
  // A joint's rotation matters when a chain joint hangs below it, or the
  // point is offset in its frame.
  std::vector<bool> rotation_used(a.joint_count(), false);
  for (int j = 0; j < a.joint_count(); ++j) {
    if (in[j] && a.parents[j] >= 0) rotation_used[a.parents[j]] = true;
  }
  if (source.other < 0 && !source.offset.isZero()) rotation_used[source.joint] = true;
  PointChain chain;
  std::vector<int> index(a.joint_count(), -1);
  for (int j = 0; j < a.joint_count(); ++j) {
    if (!in[j]) continue;
    Link link{j, a.parents[j] >= 0 ? index[a.parents[j]] : -1, -1, {}, ProportionSegmentOfJoint(j)};
    if (rotation_used[j] && refined_joint[j]) {
      const int first = FirstRotationChannel(j);
      for (int k = 0; k < 3; ++k) link.axes[k] = a.channel_types[first + k];
      chain.block_joints.push_back(j);
      link.block = static_cast<int>(chain.block_joints.size());
    }
    index[j] = static_cast<int>(chain.links.size());
    chain.links.push_back(link);
  }
  chain.terminal = index[source.joint];
  chain.other = source.other >= 0 ? index[source.other] : -1;
  chain.offset = source.offset;
  return chain;
}

// ------------------------------------------------------------------ kinematics

// r = r * R_axis(degrees), in place: a rotation about one axis mixes only the
// two other columns (12 multiply-adds instead of a 27 of a full product).
template <typename T>
void RotateColumns(ChannelType axis, const T& degrees, Eigen::Matrix<T, 3, 3>* r) {
  using std::cos;
  using std::sin;
  const T c = cos(degrees * kRadians), s = sin(degrees * kRadians);
  // Rx: (col1, col2) <- (c col1 + s col2, -s col1 + c col2); Ry: (col2, col0); Rz: (col0, col1).
  const int a = axis == ChannelType::kXrotation ? 1 : axis == ChannelType::kYrotation ? 2 : 0;
  const int b = (a + 1) % 3;
  const Eigen::Matrix<T, 3, 1> first = r->col(a), second = r->col(b);
  r->col(a) = c * first + s * second;
  r->col(b) = c * second - s * first;
}

// The reprojection residual of one visible point, in pixels.
struct PointResidual {
  const PointChain* chain;
  const std::vector<Eigen::Matrix3d>* fixed_rotations;  // every joint's local rotation at the starting pose
  double u, v;                                          // the keypoint, normalized (keypoints.h)
  double fx, fy;
  const std::vector<Eigen::Vector3d>* offsets;  // every joint's rest offset (the refiner's body)
  int scale_block = -1;  // the block of kProportionSegments factors on those offsets (estimation), -1: none

  // blocks[0] is the root position, blocks[b] the rotation of chain->block_joints[b - 1], then the scales if any.
  template <typename T>
  bool Evaluate(T const* const* blocks, T* residual) const {
    std::array<Eigen::Matrix<T, 3, 3>, kMaxLinks> rotation;
    std::array<Eigen::Matrix<T, 3, 1>, kMaxLinks> position;
    for (size_t i = 0; i < chain->links.size(); ++i) {
      const Link& link = chain->links[i];
      const Eigen::Vector3d& offset = (*offsets)[link.joint];
      if (link.parent < 0) {
        position[i] = offset.cast<T>() + Eigen::Map<const Eigen::Matrix<T, 3, 1>>(blocks[0]);
        rotation[i].setIdentity();
      } else if (scale_block >= 0 && link.segment >= 0) {
        const Eigen::Matrix<T, 3, 1> scaled = offset.cast<T>() * blocks[scale_block][link.segment];
        position[i] = position[link.parent] + rotation[link.parent] * scaled;
        rotation[i] = rotation[link.parent];
      } else {
        position[i] = position[link.parent] + rotation[link.parent] * offset;
        rotation[i] = rotation[link.parent];
      }
      if (link.block >= 0) {
        const T* angles = blocks[link.block];
        for (int k = 0; k < 3; ++k) RotateColumns(link.axes[k], angles[k], &rotation[i]);
      } else {
        rotation[i] = (rotation[i] * (*fixed_rotations)[link.joint]).eval();
      }
    }
    const Eigen::Matrix<T, 3, 1> p =
        chain->other >= 0 ? Eigen::Matrix<T, 3, 1>(T(0.5) * (position[chain->terminal] + position[chain->other]))
                          : Eigen::Matrix<T, 3, 1>(position[chain->terminal] + rotation[chain->terminal] * chain->offset);
    // World (X, Y, Z) is camera (-X, -Y, Z) (camera.h).
    if (!(p.z() > T(kMinDepthMm))) return false;
    residual[0] = fx * (-p.x() / p.z() - u);
    residual[1] = fy * (-p.y() / p.z() - v);
    return true;
  }
};

// PointResidual with its block count fixed at compile time, for Ceres's
// AutoDiffCostFunction (derivatives on the stack, one pass): called as
// (block 0, ..., block K-1, residual).
template <int K>
struct FixedPointResidual {
  PointResidual residual;
  template <typename... A>
  bool operator()(A... arguments) const {
    static_assert(sizeof...(A) == K + 1);
    const auto all = std::make_tuple(arguments...);
    using T = std::remove_pointer_t<std::tuple_element_t<K, decltype(all)>>;
    const T* blocks[] = {arguments...};
    return residual.Evaluate(blocks, std::get<K>(all));
  }
};

template <int... I>
ceres::CostFunction* MakeCost(const PointResidual& r, std::integer_sequence<int, I...>) {
  constexpr int K = sizeof...(I);
  return new ceres::AutoDiffCostFunction<FixedPointResidual<K>, 2, (I * 0 + 3)...>(new FixedPointResidual<K>{r});
}

// The same with the proportions' block last.
template <int... I>
ceres::CostFunction* MakeScaledCost(const PointResidual& r, std::integer_sequence<int, I...>) {
  constexpr int K = sizeof...(I) + 1;
  return new ceres::AutoDiffCostFunction<FixedPointResidual<K>, 2, (I * 0 + 3)..., kProportionSegments>(
      new FixedPointResidual<K>{r});
}

template <int B>
ceres::CostFunction* CostOf(const PointResidual& r) {
  return r.scale_block >= 0 ? MakeScaledCost(r, std::make_integer_sequence<int, B>())
                            : MakeCost(r, std::make_integer_sequence<int, B>());
}

// The cost of one point; its chain has `blocks` (1 to kMaxBlocks) parameter
// blocks of three, and the proportions' block after them if r.scale_block >= 0.
ceres::CostFunction* PointCost(const PointResidual& r, int blocks) {
  switch (blocks) {
    case 1: return CostOf<1>(r);
    case 2: return CostOf<2>(r);
    case 3: return CostOf<3>(r);
    case 4: return CostOf<4>(r);
    case 5: return CostOf<5>(r);
    case 6: return CostOf<6>(r);
    case 7: return CostOf<7>(r);
    case 8: return CostOf<8>(r);
    default: return CostOf<kMaxBlocks>(r);
  }
}

// weight * (factor - center) for the proportions' block.
struct ProportionPriorResidual {
  std::array<double, kProportionSegments> center;
  double weight;
  template <typename T>
  bool operator()(const T* f, T* residual) const {
    for (int s = 0; s < kProportionSegments; ++s) residual[s] = weight * (f[s] - center[s]);
    return true;
  }
};

// weight * (x - target) for a block of three (pixels per degree or per mm).
struct PriorResidual {
  std::array<double, 3> target;
  double weight;
  template <typename T>
  bool operator()(const T* x, T* residual) const {
    for (int k = 0; k < 3; ++k) residual[k] = weight * (x[k] - target[k]);
    return true;
  }
};

ceres::CostFunction* PullToward(const double* target, double weight) {
  return new ceres::AutoDiffCostFunction<PriorResidual, 3, 3>(
      new PriorResidual{{target[0], target[1], target[2]}, weight});
}

// The detector's confidence of a visible point (keypoints.h); anything
// outside (0, 1], NaN included, takes no part.
double PointWeight(const Keypoints2D& points, int p) {
  const float c = points.confidence(p);
  return c > 0.0f && c <= 1.0f ? c : 0.0;
}

}  // namespace

// ------------------------------------------------------------------ options

namespace {

struct NumberField {
  std::string_view name;
  double RefineOptions::*member;
  double lo;
  bool lo_open;
  double hi;
};

const NumberField kNumberFields[] = {
    {"refine.loss_scale", &RefineOptions::loss_scale, 0, true, 1000},
    {"refine.prior", &RefineOptions::prior, 0, false, 1000},
    {"refine.position_prior", &RefineOptions::position_prior, 0, false, 1000},
    {"refine.temporal", &RefineOptions::temporal, 0, false, 1000},
};
constexpr std::string_view kEnabledField = "refine", kIterationsField = "refine.iterations", kLossField = "refine.loss";
constexpr int kMaxIterations = 100;

std::string Text(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", v);
  return text;
}

Status CheckNumber(const NumberField& f, double v) {
  const bool low = f.lo_open ? !(v > f.lo) : !(v >= f.lo);
  if (!std::isfinite(v) || low || v > f.hi) {
    return Status::InvalidArgument(std::string(f.name) + " must be " + (f.lo_open ? "> " : ">= ") + Text(f.lo) +
                                   " and <= " + Text(f.hi) + ", got " + Text(v));
  }
  return Status::Ok();
}

Status CheckIterations(double v) {
  if (!(v >= 1 && v <= kMaxIterations) || v != std::floor(v)) {
    return Status::InvalidArgument(std::string(kIterationsField) + " must be an integer in [1, " +
                                   std::to_string(kMaxIterations) + "], got " + Text(v));
  }
  return Status::Ok();
}

Result<double> ParseNumber(std::string_view field, std::string_view value) {
  double v = 0;
  const auto [end, error] = std::from_chars(value.data(), value.data() + value.size(), v);
  if (value.empty() || error != std::errc() || end != value.data() + value.size()) {
    return Status::InvalidArgument(std::string(field) + ": '" + std::string(value) + "' is not a number");
  }
  return v;
}

}  // namespace

Status ValidateRefineOptions(const RefineOptions& options) {
  MOCAPNET_RETURN_IF_ERROR(CheckIterations(options.iterations));
  for (const NumberField& f : kNumberFields) MOCAPNET_RETURN_IF_ERROR(CheckNumber(f, options.*f.member));
  return Status::Ok();
}

Status SetRefineOption(std::string_view field, std::string_view value, RefineOptions* options) {
  if (field == kEnabledField) {
    if (value != "on" && value != "off") {
      return Status::InvalidArgument("refine must be on or off, got '" + std::string(value) + "'");
    }
    options->enabled = value == "on";
    return Status::Ok();
  }
  if (field == kLossField) {
    if (value != "huber" && value != "cauchy") {
      return Status::InvalidArgument("refine.loss must be huber or cauchy, got '" + std::string(value) + "'");
    }
    options->loss = value == "huber" ? RefineLoss::kHuber : RefineLoss::kCauchy;
    return Status::Ok();
  }
  if (field == kIterationsField) {
    MOCAPNET_ASSIGN_OR_RETURN(const double v, ParseNumber(field, value));
    MOCAPNET_RETURN_IF_ERROR(CheckIterations(v));
    options->iterations = static_cast<int>(v);
    return Status::Ok();
  }
  for (const NumberField& f : kNumberFields) {
    if (f.name != field) continue;
    MOCAPNET_ASSIGN_OR_RETURN(const double v, ParseNumber(field, value));
    MOCAPNET_RETURN_IF_ERROR(CheckNumber(f, v));
    options->*f.member = v;
    return Status::Ok();
  }
  return Status::InvalidArgument("unknown refine option '" + std::string(field) + "'");
}

const std::vector<std::string_view>& RefineOptionFields() {
  static const std::vector<std::string_view> names = [] {
    std::vector<std::string_view> n = {kEnabledField, kIterationsField, kLossField};
    for (const NumberField& f : kNumberFields) n.push_back(f.name);
    return n;
  }();
  return names;
}

std::string RefineOptionValue(const RefineOptions& options, std::string_view field) {
  if (field == kEnabledField) return options.enabled ? "on" : "off";
  if (field == kIterationsField) return std::to_string(options.iterations);
  if (field == kLossField) return options.loss == RefineLoss::kHuber ? "huber" : "cauchy";
  for (const NumberField& f : kNumberFields) {
    if (f.name == field) return Text(options.*f.member);
  }
  return "";
}

std::string DescribeRefineOptions(const RefineOptions& options) {
  std::string out;
  for (std::string_view name : RefineOptionFields()) {
    if (!out.empty()) out += ' ';
    out += std::string(name) + "=" + RefineOptionValue(options, name);
  }
  return out;
}

// ------------------------------------------------------------------ limits

namespace {
constexpr const char* kLimitsFormat = "mocapnet-channel-limits";
constexpr int kLimitsVersion = 1;
constexpr double kMaxBound = 360;
}  // namespace

Result<ChannelLimits> ReadChannelLimits(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::NotFound(path + ": cannot open channel limits");
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(text.str(), nullptr, false);
  if (j.is_discarded() || !j.is_object()) return Status::InvalidArgument(path + ": not a JSON object");
  if (j.value("format", "") != kLimitsFormat || j.value("version", 0) != kLimitsVersion) {
    return Status::InvalidArgument(path + ": not a " + kLimitsFormat + " version 1 file");
  }
  if (!j.contains("channels") || !j["channels"].is_array()) return Status::InvalidArgument(path + ": no channels array");
  const Armature& a = CanonicalArmature();
  ChannelLimits limits;
  std::vector<bool> seen(canonical::kChannelCount, false);
  for (size_t i = 0; i < j["channels"].size(); ++i) {
    const nlohmann::json& c = j["channels"][i];
    const std::string where = path + " channels[" + std::to_string(i) + "]";
    if (!c.is_object() || !c.contains("name") || !c["name"].is_string() || !c.contains("lower") ||
        !c["lower"].is_number() || !c.contains("upper") || !c["upper"].is_number()) {
      return Status::InvalidArgument(where + ": needs a name and numeric lower and upper");
    }
    const std::string name = c["name"].get<std::string>();
    int channel = -1;
    for (int k = 0; k < a.channel_count() && channel < 0; ++k) {
      if (IsRotation(a.channel_types[k]) && a.ChannelName(k) == name) channel = k;
    }
    if (channel < 0) return Status::InvalidArgument(where + ": '" + name + "' is not a canonical rotation channel");
    if (seen[channel]) return Status::InvalidArgument(where + ": '" + name + "' given twice");
    const double lower = c["lower"].get<double>(), upper = c["upper"].get<double>();
    if (!std::isfinite(lower) || !std::isfinite(upper) || lower > upper || lower < -kMaxBound || upper > kMaxBound) {
      return Status::InvalidArgument(where + " (" + name + "): bounds must be finite, lower <= upper, within [-360, 360]");
    }
    seen[channel] = true;
    limits.lower[channel] = lower;
    limits.upper[channel] = upper;
  }
  for (int k = 0; k < a.channel_count(); ++k) {
    if (IsRotation(a.channel_types[k]) && !seen[k]) {
      return Status::InvalidArgument(path + ": channel '" + a.ChannelName(k) + "' missing");
    }
  }
  return limits;
}

std::string FormatChannelLimitsJson(const ChannelLimits& limits, double margin_degrees, const std::string& source) {
  const Armature& a = CanonicalArmature();
  nlohmann::json channels = nlohmann::json::array();
  for (int k = 0; k < a.channel_count(); ++k) {
    if (!IsRotation(a.channel_types[k])) continue;
    channels.push_back({{"name", a.ChannelName(k)}, {"lower", limits.lower[k]}, {"upper", limits.upper[k]}});
  }
  const nlohmann::json j = {{"format", kLimitsFormat}, {"version", kLimitsVersion},
                            {"margin_degrees", margin_degrees}, {"source", source}, {"channels", channels}};
  return j.dump(1) + "\n";
}

// ------------------------------------------------------------------ fingers

namespace {

struct FingerRange {
  const char* bone;  // after the side letter
  double flex_lo, flex_hi;  // Z, degrees from the fixed value, right hand
  double spread;            // Y, +-degrees from the fixed value
};
constexpr FingerRange kFingerRanges[] = {
    {"Thumb1", -40, 40, 40}, {"Thumb2", -40, 40, 0},  {"Index1", -20, 90, 20}, {"Index2", -10, 100, 0},
    {"Mid1", -20, 90, 20},   {"Mid2", -10, 100, 0},   {"Ring1", -20, 90, 20},  {"Ring2", -10, 100, 0},
    {"Pinky1", -20, 90, 20}, {"Pinky2", -10, 100, 0}};

// Per canonical joint: its finger range, or null.
const std::vector<const FingerRange*>& FingerRangeOfJoint() {
  static const std::vector<const FingerRange*> table = [] {
    const Armature& a = CanonicalArmature();
    std::vector<const FingerRange*> t(a.joint_count(), nullptr);
    for (const FingerRange& f : kFingerRanges) {
      for (char side : {'r', 'l'}) t[a.FindJoint(std::string(1, side) + f.bone)] = &f;
    }
    return t;
  }();
  return table;
}

}  // namespace

bool IsFingerJoint(int joint) {
  const auto& table = FingerRangeOfJoint();
  return joint >= 0 && joint < static_cast<int>(table.size()) && table[joint] != nullptr;
}

ChannelLimits WithFingerRanges(const ChannelLimits& training) {
  const Armature& a = CanonicalArmature();
  ChannelLimits out = training;
  for (int j = 0; j < a.joint_count(); ++j) {
    const FingerRange* f = FingerRangeOfJoint()[j];
    if (!f) continue;
    const bool left = a.names[j][0] == 'l';
    for (int k = a.first_channel[j]; k < a.first_channel[j] + a.channel_counts[j]; ++k) {
      if (training.Refined(k)) continue;
      const double v = training.lower[k];
      if (a.channel_types[k] == ChannelType::kZrotation) {
        out.lower[k] = v + (left ? -f->flex_hi : f->flex_lo);
        out.upper[k] = v + (left ? -f->flex_lo : f->flex_hi);
      } else if (a.channel_types[k] == ChannelType::kYrotation && f->spread > 0) {
        out.lower[k] = v - f->spread;
        out.upper[k] = v + f->spread;
      }
    }
  }
  return out;
}

// ------------------------------------------------------------------ refiner

Refiner::Refiner(const RefineOptions& options, const ChannelLimits& limits, const BodyProportions& proportions)
    : options_(options), limits_(limits), proportions_(proportions), body_(ScaledArmature(proportions)) {
  const Armature& a = CanonicalArmature();
  auto chains = std::make_unique<Chains>();
  std::vector<bool> refined(a.joint_count(), false);
  for (int j = 0; j < a.joint_count(); ++j) {
    refined[j] = IsRefinedJoint(limits, j);
    if (refined[j]) chains->joints.push_back(j);
  }
  const auto& sources = ObservablePointSources();
  for (int p = 0; p < keypoints::kPointCount; ++p) chains->points[p] = BuildChain(sources[p], refined);
  chains_ = std::move(chains);
}

Refiner::~Refiner() = default;

Result<std::shared_ptr<const Refiner>> Refiner::Create(const RefineOptions& options, const ChannelLimits& limits,
                                                       const BodyProportions& proportions) {
  MOCAPNET_RETURN_IF_ERROR(ValidateRefineOptions(options));
  MOCAPNET_RETURN_IF_ERROR(ValidateBodyProportions(proportions));
  for (int k = 0; k < canonical::kChannelCount; ++k) {
    if (IsRotation(CanonicalArmature().channel_types[k]) &&
        !(std::isfinite(limits.lower[k]) && std::isfinite(limits.upper[k]) && limits.lower[k] <= limits.upper[k])) {
      return Status::InvalidArgument("channel limits of " + CanonicalArmature().ChannelName(k) +
                                     " must be finite with lower <= upper");
    }
  }
  auto refiner = std::make_shared<const Refiner>(options, limits, proportions);
  for (const PointChain& c : refiner->chains_->points) {
    if (static_cast<int>(c.links.size()) > kMaxLinks || 1 + static_cast<int>(c.block_joints.size()) > kMaxBlocks) {
      return Status::Internal("refine: a point's kinematic chain exceeds the built-in bounds");
    }
  }
  return std::shared_ptr<const Refiner>(std::move(refiner));
}

Result<std::shared_ptr<const Refiner>> Refiner::WithProportions(const BodyProportions& proportions) const {
  return Create(options_, limits_, proportions);
}

namespace {

std::optional<double> MeanPixels(const double* channels, const Keypoints2D& points, const Camera& camera,
                                 const Armature& body);

// Whether channel k is kept within its limits (else wrapped after the solve).
bool Bounded(const ChannelLimits& limits, int joint, int k) {
  return joint != kRoot && limits.Refined(k) && limits.upper[k] - limits.lower[k] < kUnboundedSpanDegrees;
}

// Adds the rotation block of `joint` at x: bounds, and a manifold holding its unrefined channels.
void AddRotationBlock(const ChannelLimits& limits, int joint, double* x, ceres::Problem* problem) {
  const int first = FirstRotationChannel(joint);
  double* block = x + first;
  problem->AddParameterBlock(block, 3);
  std::vector<int> constant;
  for (int k = 0; k < 3; ++k) {
    const int c = first + k;
    if (joint != kRoot && !limits.Refined(c)) {
      constant.push_back(k);
    } else if (Bounded(limits, joint, c)) {
      problem->SetParameterLowerBound(block, k, limits.lower[c]);
      problem->SetParameterUpperBound(block, k, limits.upper[c]);
    }
  }
  if (!constant.empty()) problem->SetManifold(block, new ceres::SubsetManifold(3, constant));
}

// The network's channels clamped into the limits: where a fit starts.
std::array<double, canonical::kChannelCount> ClampedStart(const ChannelLimits& limits, const std::vector<int>& joints,
                                                          const std::array<double, canonical::kChannelCount>& channels) {
  std::array<double, canonical::kChannelCount> x = channels;
  for (int joint : joints) {
    const int first = FirstRotationChannel(joint);
    for (int k = first; k < first + 3; ++k) {
      if (Bounded(limits, joint, k)) x[k] = std::clamp(x[k], limits.lower[k], limits.upper[k]);
    }
  }
  return x;
}

// Wraps the unbounded channels to (-180, 180] after a solve.
void WrapUnbounded(const ChannelLimits& limits, const std::vector<int>& joints, double* x) {
  for (int joint : joints) {
    const int first = FirstRotationChannel(joint);
    for (int k = first; k < first + 3; ++k) {
      if (!Bounded(limits, joint, k)) x[k] = Wrap(x[k]);
    }
  }
}

bool AllFinite(const double* x, int n) {
  for (int k = 0; k < n; ++k) {
    if (!std::isfinite(x[k])) return false;
  }
  return true;
}

// The prior of joint's rotation channels, pixels per degree.
double RotationPrior(const RefineOptions& options, int joint) {
  return options.prior * (IsFingerJoint(joint) ? kFingerPriorFactor : 1.0);
}

// One frame's part of a problem: the blocks at x (bounds and manifolds) of
// the root position and of the refined joints a visible point depends on, a
// reprojection residual per visible point of positive confidence, the prior
// toward `network` and, with `previous`, the pull toward it. A refined joint
// no visible point depends on is set in x to the minimum of its two priors
// alone (without a previous frame the network's value, with one
// (n + t q) / (1 + t), t = options.temporal, within its limits): the solve
// would reach the same and costs less without it. `fixed` gets every joint's local rotation at x and must
// outlive the solve; `scales`, if set, is the proportions' block every
// point's kinematics multiply by. Returns the number of points added.
int AddFrame(const Refiner::Chains& chains, const RefineOptions& options, const ChannelLimits& limits,
             const std::vector<Eigen::Vector3d>& offsets, const Keypoints2D& points, const Camera& camera,
             const double* network, const double* previous, double* scales, double* x,
             std::vector<Eigen::Matrix3d>* fixed, ceres::Problem* problem) {
  const Armature& a = CanonicalArmature();
  std::vector<int> used;  // visible points of positive confidence
  std::vector<bool> observed(a.joint_count(), false);
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    if (!points.visible(p) || !(PointWeight(points, p) > 0)) continue;
    used.push_back(p);
    for (int joint : chains.points[p].block_joints) observed[joint] = true;
  }
  if (used.empty()) return 0;
  // Prior toward the network, and toward the previous frame (unwrapped to
  // within 180 degrees of the network's angle, so a turn through +-180 is short).
  std::array<double, canonical::kChannelCount> before{};
  if (previous) {
    for (int k = 0; k < canonical::kChannelCount; ++k) {
      before[k] = IsRotation(a.channel_types[k]) ? network[k] + Wrap(previous[k] - network[k]) : previous[k];
    }
  }
  for (int joint : chains.joints) {
    if (observed[joint] || !previous || !(RotationPrior(options, joint) > 0)) continue;
    const int first = FirstRotationChannel(joint);
    for (int k = first; k < first + 3; ++k) {
      if (joint != kRoot && !limits.Refined(k)) continue;
      x[k] = (network[k] + options.temporal * before[k]) / (1 + options.temporal);
      if (Bounded(limits, joint, k)) x[k] = std::clamp(x[k], limits.lower[k], limits.upper[k]);
    }
  }
  fixed->resize(a.joint_count());
  for (int j = 0; j < a.joint_count(); ++j) (*fixed)[j] = LocalRotation(a, j, x);
  problem->AddParameterBlock(x, 3);  // the root position
  for (int joint : chains.joints) {
    if (observed[joint]) AddRotationBlock(limits, joint, x, problem);
  }
  for (int p : used) {
    const PointChain& chain = chains.points[p];
    std::vector<double*> blocks = {x};
    for (int joint : chain.block_joints) blocks.push_back(x + FirstRotationChannel(joint));
    const int rotation_blocks = static_cast<int>(blocks.size());
    if (scales) blocks.push_back(scales);
    ceres::CostFunction* cost = PointCost(PointResidual{&chain, fixed, points.u(p), points.v(p), camera.fx, camera.fy,
                                                        &offsets, scales ? rotation_blocks : -1},
                                          rotation_blocks);
    ceres::LossFunction* rho = options.loss == RefineLoss::kHuber
                                   ? static_cast<ceres::LossFunction*>(new ceres::HuberLoss(options.loss_scale))
                                   : new ceres::CauchyLoss(options.loss_scale);
    problem->AddResidualBlock(cost, new ceres::ScaledLoss(rho, PointWeight(points, p), ceres::TAKE_OWNERSHIP), blocks);
  }
  const auto add_priors = [&](double* block, int first, double weight) {
    if (weight > 0) problem->AddResidualBlock(PullToward(network + first, weight), nullptr, block);
    const double temporal = weight * std::sqrt(options.temporal);
    if (previous && temporal > 0) problem->AddResidualBlock(PullToward(before.data() + first, temporal), nullptr, block);
  };
  add_priors(x, 0, options.position_prior);
  for (int joint : chains.joints) {
    if (!observed[joint]) continue;
    const int first = FirstRotationChannel(joint);
    add_priors(x + first, first, RotationPrior(options, joint));
  }
  return static_cast<int>(used.size());
}

ceres::Solver::Options SolverOptions(int iterations) {
  ceres::Solver::Options so;
  so.max_num_iterations = iterations;
  so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.function_tolerance = 1e-4;  // a relative cost change of 1e-4 is far below a pixel
  // Steps are still projected onto the limits (Ceres clamps every bounded
  // coordinate); the line search Ceres adds on bounded problems doubled the
  // Jacobian evaluations for no accuracy measured (models/README.md).
  so.max_num_line_search_step_size_iterations = 0;
  return so;
}

}  // namespace

namespace {

// Fits x (a canonical row, starting at `network`) to the keypoints through
// `offsets` (a body of the canonical hierarchy), with root_only over the
// root's position and rotation alone: true if the solve gave a usable,
// finite pose of lower cost, which x then holds (unbounded channels
// wrapped); else x is unspecified. `points_added` gets the points that took part.
bool Fit(const Refiner::Chains& chains, const RefineOptions& options, const ChannelLimits& limits,
         const std::vector<Eigen::Vector3d>& offsets, const Keypoints2D& points, const Camera& camera,
         const double* network, const double* previous, double* x, int* points_added, int* iterations,
         bool root_only) {
  ceres::Problem::Options po;
  po.disable_all_safety_checks = true;  // the blocks are built right here, once each
  ceres::Problem problem(po);
  std::vector<Eigen::Matrix3d> fixed;
  *points_added = AddFrame(chains, options, limits, offsets, points, camera, network, previous, nullptr, x, &fixed,
                           &problem);
  if (*points_added == 0) return false;
  if (root_only) {
    for (int joint : chains.joints) {
      double* block = x + FirstRotationChannel(joint);
      if (joint != kRoot && problem.HasParameterBlock(block)) problem.SetParameterBlockConstant(block);
    }
  }
  ceres::Solver::Summary summary;
  ceres::Solve(SolverOptions(options.iterations), &problem, &summary);
  if (iterations) *iterations = static_cast<int>(summary.iterations.size()) - 1;
  if (!(summary.IsSolutionUsable() && AllFinite(x, canonical::kChannelCount) &&
        summary.final_cost < summary.initial_cost)) {
    return false;
  }
  WrapUnbounded(limits, chains.joints, x);
  return true;
}

}  // namespace

RefineStats Refiner::Refine(const Keypoints2D& points, const Camera& camera, const double* previous,
                            PoseEstimate* estimate) const {
  RefineStats stats;
  if (estimate->result != FrameResult::kOk) return stats;
  std::array<double, canonical::kChannelCount> x = ClampedStart(limits_, chains_->joints, estimate->channels);
  // A pose with a point behind the camera has no reprojection error to
  // minimize: the solver could not even start.
  const std::optional<double> initial = MeanPixels(x.data(), points, camera, body_);
  if (!initial) return stats;
  const std::array<double, canonical::kChannelCount> network = x;
  const bool fitted = Fit(*chains_, options_, limits_, body_.offsets, points, camera, network.data(), previous,
                          x.data(), &stats.points, &stats.iterations, false);
  if (stats.points == 0) return stats;
  stats.initial_pixels = *initial;
  if (fitted) {
    estimate->channels = x;
    stats.refined = true;
  }
  if (stats.refined && !proportions_.canonical()) {
    // The output pass: the root's position and rotation refitted through
    // the canonical lengths the output keeps, from the pose fitted through
    // the performer's and pulled toward it; the limbs keep their angles.
    const std::array<double, canonical::kChannelCount> performer = estimate->channels;
    int unused = 0;
    if (Fit(*chains_, options_, limits_, CanonicalArmature().offsets, points, camera, performer.data(), previous,
            x.data(), &unused, nullptr, true)) {
      std::copy_n(x.begin(), 6, estimate->channels.begin());  // the root's position and rotation, nothing else
    }
  }
  stats.final_pixels = MeanPixels(estimate->channels.data(), points, camera, CanonicalArmature()).value_or(0.0);
  return stats;
}

ProportionFit Refiner::EstimateProportions(std::span<const Keypoints2D> points, const Camera& camera,
                                           std::span<const PoseEstimate> estimates) const {
  ProportionFit fit;
  fit.proportions = proportions_;
  std::vector<size_t> usable;
  for (size_t i = 0; i < points.size() && i < estimates.size(); ++i) {
    if (estimates[i].result != FrameResult::kOk) continue;
    const auto x = ClampedStart(limits_, chains_->joints, estimates[i].channels);
    if (points[i].VisibleCount() > 0 && MeanPixels(x.data(), points[i], camera, body_)) usable.push_back(i);
  }
  std::vector<size_t> chosen;
  const size_t n = std::min<size_t>(usable.size(), kProportionFrames);
  for (size_t k = 0; k < n; ++k) chosen.push_back(usable[k * usable.size() / n]);  // evenly spread, in order
  if (chosen.empty()) return fit;

  // The factors multiply the canonical lengths, starting from the refiner's own.
  const Armature& canonical_body = CanonicalArmature();
  std::array<double, kProportionSegments> scales;
  for (int s = 0; s < kProportionSegments; ++s) scales[s] = proportions_.factors[s];
  std::vector<std::array<double, canonical::kChannelCount>> x(chosen.size()), network(chosen.size());
  std::vector<std::vector<Eigen::Matrix3d>> fixed(chosen.size());
  ceres::Problem::Options po;
  po.disable_all_safety_checks = true;
  ceres::Problem problem(po);
  problem.AddParameterBlock(scales.data(), kProportionSegments);
  for (int s = 0; s < kProportionSegments; ++s) {
    const double center = proportions_.factors[s];
    problem.SetParameterLowerBound(scales.data(), s, std::max(kMinProportion, center - kProportionBound));
    problem.SetParameterUpperBound(scales.data(), s, std::min(kMaxProportion, center + kProportionBound));
  }
  double initial = 0;
  int frames = 0;
  for (size_t k = 0; k < chosen.size(); ++k) {
    const size_t i = chosen[k];
    x[k] = network[k] = ClampedStart(limits_, chains_->joints, estimates[i].channels);
    initial += *MeanPixels(x[k].data(), points[i], camera, body_);
    frames += AddFrame(*chains_, options_, limits_, canonical_body.offsets, points[i], camera, network[k].data(),
                       nullptr, scales.data(), x[k].data(), &fixed[k], &problem) > 0;
  }
  if (frames == 0) return fit;
  // Pulled toward the refiner's own proportions (1 for a canonical refiner).
  problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<ProportionPriorResidual, kProportionSegments, kProportionSegments>(
          new ProportionPriorResidual{proportions_.factors, kProportionPrior * std::sqrt(double(frames))}),
      nullptr, scales.data());

  ceres::Solver::Options so = SolverOptions(kProportionIterations);
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;  // block-diagonal frames coupled only by the factors
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);

  fit.frames = static_cast<int>(chosen.size());
  fit.initial_pixels = initial / chosen.size();
  fit.final_pixels = fit.initial_pixels;
  if (!(summary.IsSolutionUsable() && summary.final_cost < summary.initial_cost &&
        AllFinite(scales.data(), kProportionSegments))) {
    return fit;
  }
  BodyProportions found;
  for (int s = 0; s < kProportionSegments; ++s) found.factors[s] = scales[s];
  if (!ValidateBodyProportions(found).ok()) return fit;
  fit.proportions = found;
  fit.estimated = true;
  const Armature body = ScaledArmature(found);
  double final = 0;
  for (size_t k = 0; k < chosen.size(); ++k) {
    final += MeanPixels(x[k].data(), points[chosen[k]], camera, body).value_or(0.0);
  }
  fit.final_pixels = final / chosen.size();
  return fit;
}

void Refiner::RefineFrames(std::span<const Keypoints2D> points, const Camera& camera, std::span<PoseEstimate> estimates,
                           std::span<RefineStats> stats) const {
  for (size_t i = 0; i < points.size(); ++i) {
    const RefineStats s = Refine(points[i], camera, nullptr, &estimates[i]);
    if (!stats.empty()) stats[i] = s;
  }
}

void Refiner::RefineSequence(std::span<const Keypoints2D> points, const Camera& camera,
                             std::span<PoseEstimate> estimates, RefineSequenceState* state,
                             std::span<RefineStats> stats) const {
  for (size_t i = 0; i < points.size(); ++i) {
    const RefineStats s = Refine(points[i], camera, state->previous ? state->previous->data() : nullptr, &estimates[i]);
    if (!stats.empty()) stats[i] = s;
    if (estimates[i].result == FrameResult::kOk) state->previous = estimates[i].channels;
  }
}

namespace {
// The mean pixel distance over the visible points, or nullopt if one of them
// is not in front of the camera (no projection).
std::optional<double> MeanPixels(const double* channels, const Keypoints2D& points, const Camera& camera,
                                 const Armature& body) {
  JointTransforms pose;
  ForwardKinematics(body, channels, &pose);
  const std::array<Eigen::Vector3d, keypoints::kPointCount> world = ObservablePoints(pose);
  double sum = 0;
  int n = 0;
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    if (!points.visible(p)) continue;
    const Eigen::Vector3d c = WorldToCamera(world[p]);
    if (!(c.z() > kMinDepthMm)) return std::nullopt;
    const Eigen::Vector2d pixel = camera.Project(c);
    sum += (pixel - Eigen::Vector2d(points.u(p) * camera.fx + camera.cx, points.v(p) * camera.fy + camera.cy)).norm();
    ++n;
  }
  return n ? sum / n : 0.0;
}
}  // namespace

double ReprojectionPixels(const double* channels, const Keypoints2D& points, const Camera& camera) {
  return MeanPixels(channels, points, camera, CanonicalArmature()).value_or(0.0);
}

double ReprojectionPixels(const double* channels, const Keypoints2D& points, const Camera& camera,
                          const Armature& body) {
  return MeanPixels(channels, points, camera, body).value_or(0.0);
}

}  // namespace mocapnet
