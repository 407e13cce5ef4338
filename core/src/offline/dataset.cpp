#include "mocapnet/offline/dataset.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "mocapnet/kinematics.h"
#include "mocapnet/offline/retarget.h"

namespace mocapnet {

namespace {

using K = keypoints::Body;

using offline::Random;
using offline::SplitMix64;

double Uniform(Random* rng, double lo, double hi) { return rng->Uniform(lo, hi); }

// A keyed bijection of [0, n): a 4-round Feistel network on the smallest
// even-bit domain >= n, cycle-walked back into range. It shuffles an epoch
// without storing a permutation.
std::int64_t Permute(std::int64_t index, std::int64_t n, std::uint64_t key) {
  if (n <= 1) return 0;
  int bits = 2;
  while ((std::int64_t{1} << bits) < n) bits += 2;
  const int half = bits / 2;
  const std::uint64_t mask = (std::uint64_t{1} << half) - 1;
  std::uint64_t x = static_cast<std::uint64_t>(index);
  do {
    std::uint64_t left = x >> half, right = x & mask;
    for (int round = 0; round < 4; ++round) {
      const std::uint64_t f = SplitMix64(right ^ (key + 0x632BE59BD9B4E019ull * (round + 1))) & mask;
      const std::uint64_t next = left ^ f;
      left = right;
      right = next;
    }
    x = (left << half) | right;
  } while (x >= static_cast<std::uint64_t>(n));
  return static_cast<std::int64_t>(x);
}

// The channels the paper perturbs: r/l shoulder, elbow, hand, hip, knee, foot.
const std::vector<int>& PerturbedChannels() {
  static const std::vector<int> channels = [] {
    std::vector<int> out;
    const Armature& a = CanonicalArmature();
    for (const char* name : {"rShldr", "lShldr", "rForeArm", "lForeArm", "rHand", "lHand", "rThigh", "lThigh",
                             "rShin", "lShin", "rFoot", "lFoot"}) {
      const int j = canonical::Joint(name);
      for (int k = 0; k < 3; ++k) out.push_back(a.first_channel[j] + k);
    }
    return out;
  }();
  return channels;
}

struct RootChannels {
  int x, y, z, rx, ry, rz;
};
const RootChannels& Root() {
  static const RootChannels r = [] {
    const Armature& a = CanonicalArmature();
    return RootChannels{a.FindChannel(0, ChannelType::kXposition), a.FindChannel(0, ChannelType::kYposition),
                        a.FindChannel(0, ChannelType::kZposition), a.FindChannel(0, ChannelType::kXrotation),
                        a.FindChannel(0, ChannelType::kYrotation), a.FindChannel(0, ChannelType::kZrotation)};
  }();
  return r;
}

// Möller-Trumbore along the ray from the camera centre to `p`: returns the
// fraction t of |p| at which triangle (a, b, c) is hit, or a value > 1.
double RayHit(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
              const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const Eigen::Vector3d h = p.cross(e2);
  const double det = e1.dot(h);
  if (std::fabs(det) < 1e-12) return 2.0;
  const double inv = 1.0 / det;
  const Eigen::Vector3d s = -a;
  const double u = inv * s.dot(h);
  if (u < 0.0 || u > 1.0) return 2.0;
  const Eigen::Vector3d q = s.cross(e1);
  const double v = inv * p.dot(q);
  if (v < 0.0 || u + v > 1.0) return 2.0;
  return inv * e2.dot(q);
}

bool IsHandPointOf(int point, int wrist) {
  if (wrist == K::kLWrist) return point >= keypoints::kLeftHandFirst && point < keypoints::kRightHandFirst;
  if (wrist == K::kRWrist) return point >= keypoints::kRightHandFirst;
  return false;
}

// Rows [first, end) of clip `clip`.
std::pair<int, int> ClipRows(const PoseLibrary& library, size_t clip) {
  const int end = clip + 1 < library.clip_first_pose.size() ? library.clip_first_pose[clip + 1] : library.pose_count();
  return {library.clip_first_pose[clip], end};
}

// The daz files hold the joints retargeting leaves at rest (fingers, eyes,
// collars, buttocks) at one constant pose, not always zero (the fingers are
// slightly curled). So that those channels stay constant over the library
// (the trainer gives encoders only to channels that vary), the retargeted
// clips' rows take the daz rows' mean there; without daz clips they stay at rest.
void FillUndrivenChannels(const std::vector<Convention>& conventions, PoseLibrary* library) {
  Eigen::RowVectorXd daz_sum = Eigen::RowVectorXd::Zero(canonical::kChannelCount);
  int daz_rows = 0;
  for (size_t clip = 0; clip < conventions.size(); ++clip) {
    if (conventions[clip] != Convention::kCanonical) continue;
    const auto [first, end] = ClipRows(*library, clip);
    daz_sum += library->poses.middleRows(first, end - first).colwise().sum();
    daz_rows += end - first;
  }
  if (daz_rows == 0) return;
  const Armature& a = CanonicalArmature();
  for (size_t clip = 0; clip < conventions.size(); ++clip) {
    const auto [first, end] = ClipRows(*library, clip);
    for (int c = 0; c < canonical::kChannelCount; ++c) {
      if (DrivesJoint(conventions[clip], a.channel_joints[c])) continue;
      library->poses.col(c).segment(first, end - first).setConstant(daz_sum[c] / daz_rows);
    }
  }
}

}  // namespace

double WrapDegrees(double degrees) {
  double d = std::fmod(degrees, 360.0);
  if (d <= -180.0) d += 360.0;
  if (d > 180.0) d -= 360.0;
  return d;
}

void TurnRootAboutVertical(double heading, double* row) {
  const Armature& a = CanonicalArmature();
  const int z = a.FindChannel(0, ChannelType::kZrotation), y = a.FindChannel(0, ChannelType::kYrotation),
            x = a.FindChannel(0, ChannelType::kXrotation);
  const Eigen::Matrix3d r = AxisRotation(ChannelType::kYrotation, heading) * LocalRotation(a, 0, row);
  constexpr double kDegrees = 180.0 / M_PI;
  const double b = std::asin(std::clamp(-r(2, 0), -1.0, 1.0)) * kDegrees;
  const double za = std::atan2(r(1, 0), r(0, 0)) * kDegrees, xa = std::atan2(r(2, 1), r(2, 2)) * kDegrees;
  const double zb = WrapDegrees(za + 180.0), xb = WrapDegrees(xa + 180.0);
  const bool first = std::fabs(za) + std::fabs(xa) <= std::fabs(zb) + std::fabs(xb);
  row[z] = first ? za : zb;
  row[y] = first ? b : WrapDegrees(180.0 - b);
  row[x] = first ? xa : xb;
}

OrientationClass ClassA() { return OrientationClass{"A", 0.0, 180.0, 35.0, 35.0}; }

std::vector<OrientationClass> HeadingSectors(int classes) {
  std::vector<OrientationClass> out;
  const char* paper_names[2] = {"B", "C"};
  for (int k = 0; k < classes; ++k) {
    OrientationClass c;
    c.name = classes == 2 ? paper_names[k] : "sector" + std::to_string(k);
    c.ry_center = WrapDegrees(360.0 * k / classes);
    c.ry_half_width = 180.0 / classes;
    out.push_back(c);
  }
  return out;
}

int SectorOf(double ry_degrees, int classes) {
  const double width = 360.0 / classes;
  double shifted = std::fmod(ry_degrees + width / 2.0, 360.0);
  if (shifted < 0) shifted += 360.0;
  return std::min(classes - 1, static_cast<int>(shifted / width));
}

Result<PoseLibrary> LoadPoseLibrary(const std::vector<std::string>& paths, const LibraryOptions& options) {
  if (options.stride < 1) return Status::InvalidArgument("stride must be at least 1");
  if (paths.empty()) return Status::InvalidArgument("no motion files given");
  std::vector<double> rows;
  PoseLibrary library;
  int total = 0;
  std::vector<Convention> conventions;  // per clip
  for (const std::string& path : paths) {
    Result<CanonicalClip> clip = ReadCanonicalClip(path);
    if (!clip.ok()) return clip.status();
    conventions.push_back(clip->convention);
    const std::string base = std::filesystem::path(path).filename().string();
    int stride = options.stride;
    double frame_time = clip->motion.frame_time;
    bool mislabelled = false;
    for (const std::string& prefix : options.sixty_fps_prefixes) {
      if (base.rfind(prefix, 0) != 0) continue;
      stride = std::max(1, stride / 2);
      frame_time = kSixtyFpsFrameTime;
      mislabelled = true;
    }
    // The stride is for 120 fps captures: a file at another rate (the 60 fps
    // iClone conversions) keeps poses as far apart in time.
    if (!mislabelled && frame_time > 0) {
      stride = std::max(1, static_cast<int>(std::lround(options.stride * kCmuFrameTime / frame_time)));
    }
    const MotionMatrix& f = clip->motion.frames;
    library.clip_names.push_back(path);
    library.clip_first_pose.push_back(total);
    library.clip_pose_interval.push_back(frame_time * stride);
    for (int r = clip->tpose_first ? 1 : 0; r < f.rows(); r += stride) {
      rows.insert(rows.end(), f.row(r).data(), f.row(r).data() + f.cols());
      ++total;
    }
  }
  library.poses = Eigen::Map<MotionMatrix>(rows.data(), total, canonical::kChannelCount);
  FillUndrivenChannels(conventions, &library);
  return library;
}

Result<std::vector<std::string>> ReadSplitList(const std::string& list_path, const std::string& root,
                                               const std::string& which) {
  Result<std::string> text = ReadWholeFile(list_path);
  if (!text.ok()) return text.status();
  std::istringstream in(*text);
  std::string line;
  std::vector<std::string> chosen, excluded;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (const size_t hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream fields(line);
    std::string kind, path;
    if (!(fields >> kind)) continue;
    if (!(fields >> path) || (kind != "train" && kind != "validation" && kind != "exclude")) {
      return Status::InvalidArgument(list_path + ":" + std::to_string(number) +
                                     ": expected 'train|validation|exclude <path>'");
    }
    const std::string full = (std::filesystem::path(root) / path).string();
    if (kind == "exclude") excluded.push_back(full);
    if (kind == which) chosen.push_back(full);
  }
  std::vector<std::string> out;
  for (const std::string& p : chosen) {
    if (std::find(excluded.begin(), excluded.end(), p) != excluded.end()) continue;
    if (!std::filesystem::exists(p)) return Status::NotFound(list_path + ": listed file " + p + " does not exist");
    out.push_back(p);
  }
  if (out.empty()) return Status::InvalidArgument(list_path + ": no '" + which + "' files");
  return out;
}

void ApplySelfOcclusion(const std::array<Eigen::Vector3d, keypoints::kPointCount>& cam, const Camera& camera,
                        const OcclusionOptions& o, Keypoints2D* points) {
  if (!o.enabled) return;
  struct Sphere {
    Eigen::Vector3d centre;
    double radius;
    int own;  // the point at the centre (-1: none)
  };
  const Sphere spheres[] = {
      {0.5 * (cam[K::kREar] + cam[K::kLEar]), o.head_radius_mm, -1},
      {cam[K::kRShoulder], o.shoulder_radius_mm, K::kRShoulder},
      {cam[K::kLShoulder], o.shoulder_radius_mm, K::kLShoulder},
      {cam[K::kRElbow], o.elbow_radius_mm, K::kRElbow},
      {cam[K::kLElbow], o.elbow_radius_mm, K::kLElbow},
      {cam[K::kRWrist], o.wrist_radius_mm, K::kRWrist},
      {cam[K::kLWrist], o.wrist_radius_mm, K::kLWrist},
      {cam[K::kRHip], o.hip_radius_mm, K::kRHip},
      {cam[K::kLHip], o.hip_radius_mm, K::kLHip},
      {cam[K::kRKnee], o.knee_radius_mm, K::kRKnee},
      {cam[K::kLKnee], o.knee_radius_mm, K::kLKnee},
      {cam[K::kRAnkle], o.ankle_radius_mm, K::kRAnkle},
      {cam[K::kLAnkle], o.ankle_radius_mm, K::kLAnkle},
  };
  const int torso[4] = {K::kRShoulder, K::kLShoulder, K::kLHip, K::kRHip};
  std::array<bool, keypoints::kPointCount> hidden{};
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    if (p == K::kNeck || p == K::kMidHip) continue;
    const Eigen::Vector3d& P = cam[p];
    const bool corner = std::find(std::begin(torso), std::end(torso), p) != std::end(torso);
    if (!corner) {
      const double limit = 1.0 - o.torso_margin_mm / P.norm();
      const double t1 = RayHit(P, cam[torso[0]], cam[torso[1]], cam[torso[2]]);
      const double t2 = RayHit(P, cam[torso[0]], cam[torso[2]], cam[torso[3]]);
      if ((t1 > 0 && t1 < limit) || (t2 > 0 && t2 < limit)) {
        hidden[p] = true;
        continue;
      }
    }
    const Eigen::Vector2d pix = camera.Project(P);
    for (const Sphere& s : spheres) {
      if (s.own == p || IsHandPointOf(p, s.own)) continue;
      if (P.z() <= s.centre.z() + 0.25 * s.radius) continue;
      const double projected_radius = s.radius * camera.fx / s.centre.z();
      if ((camera.Project(s.centre) - pix).norm() < projected_radius) {
        hidden[p] = true;
        break;
      }
    }
  }
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    if (hidden[p]) points->Hide(p);
  }
}

SampleGenerator::SampleGenerator(const PoseLibrary* library, GeneratorOptions options,
                                 OrientationClass orientation, std::uint64_t class_salt)
    : library_(library), options_(std::move(options)), orientation_(std::move(orientation)),
      class_salt_(class_salt) {
  const DetectorAugmentation& aug = options_.augmentation;
  if (!aug.enabled) {
    bodies_.push_back(ScaledArmature(options_.body));
    return;
  }
  // The same bodies for every class and thread: they depend on the seed only.
  Random rng = Random::FromSeed(SplitMix64(options_.seed ^ 0xB0D1E5ull));
  for (int v = 0; v < std::max(1, aug.proportion_variants); ++v) {
    BodyProportions body;
    for (double& f : body.factors) f = Uniform(&rng, 1.0 - aug.proportion_spread, 1.0 + aug.proportion_spread);
    bodies_.push_back(ScaledArmature(body));
  }
}

std::int64_t SampleGenerator::epoch_size() const {
  return static_cast<std::int64_t>(library_->pose_count()) * options_.repeats;
}

std::int64_t SampleGenerator::PoseOfSample(std::uint64_t epoch, std::int64_t index) const {
  // Indices past the epoch's size continue with a fresh permutation.
  const std::int64_t size = epoch_size();
  const std::uint64_t lap = static_cast<std::uint64_t>(index / size);
  const std::uint64_t key = SplitMix64(options_.seed ^ SplitMix64(class_salt_ ^ (epoch * 0xD1B54A32D192ED03ull)) ^
                                       SplitMix64(lap + 0x5851F42D4C957F2Dull));
  return Permute(index % size, size, key) % library_->pose_count();
}

bool SampleGenerator::Render(const double* row, Sample* out, Random* rng, bool perturb,
                             bool realism) const {
  return RenderWith({&options_.camera, &CanonicalArmature()}, row, out, rng, perturb, realism);
}

bool SampleGenerator::RenderWith(const Setup& setup, const double* row, Sample* out, Random* rng,
                                 bool perturb, bool realism) const {
  std::copy(row, row + canonical::kChannelCount, out->target.begin());
  if (perturb) {
    for (int c : PerturbedChannels()) {
      out->target[c] += Uniform(rng, -options_.perturb_degrees, options_.perturb_degrees);
    }
  }
  thread_local JointTransforms pose;
  ForwardKinematics(*setup.armature, out->target.data(), &pose);
  const std::array<Eigen::Vector3d, keypoints::kPointCount> world = ObservablePoints(pose);
  std::array<Eigen::Vector3d, keypoints::kPointCount> cam;
  const Camera& camera = *setup.camera;
  Keypoints2D& k = out->keypoints;
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    cam[p] = WorldToCamera(world[p]);
    if (cam[p].z() < 1.0) return false;
    if (!camera.InFrame(camera.Project(cam[p]))) return false;
    k.Set(p, static_cast<float>(cam[p].x() / cam[p].z()), static_cast<float>(cam[p].y() / cam[p].z()));
  }
  const Keypoints2D unoccluded = k;
  ApplySelfOcclusion(cam, camera, options_.occlusion, &k);
  if (realism) {
    if (options_.augmentation.enabled) Augment(unoccluded, rng, &k);
    const double sigma = Uniform(rng, 0.0, options_.max_noise_pixels * camera.width / 1920.0);
    for (int p = 0; p < keypoints::kPointCount; ++p) {
      if (!k.visible(p)) continue;
      const double du = sigma * rng->Normal() / camera.fx;
      const double dv = sigma * rng->Normal() / camera.fy;
      k.Set(p, static_cast<float>(k.u(p) + du), static_cast<float>(k.v(p) + dv));
      if (p != K::kNeck && p != K::kMidHip && Uniform(rng, 0.0, 1.0) < options_.drop_probability) k.Hide(p);
    }
  }
  return BuildNetworkInput(k, out->input.data());
}

// Guesses are in normalized coordinates, relative to the 2D torso, so they
// do not depend on the lens.
void SampleGenerator::Augment(const Keypoints2D& unoccluded, Random* rng, Keypoints2D* k) const {
  const DetectorAugmentation& aug = options_.augmentation;
  const double torso = std::hypot(unoccluded.u(K::kNeck) - unoccluded.u(K::kMidHip),
                                  unoccluded.v(K::kNeck) - unoccluded.v(K::kMidHip));
  const double sigma = aug.guess_sigma_torso * torso;
  for (int p = 0; p < keypoints::kPointCount; ++p) {
    if (k->visible(p) || !unoccluded.visible(p) || Uniform(rng, 0.0, 1.0) >= aug.hidden_reported) continue;
    const double u = unoccluded.u(p) + rng->Normal(0.0, sigma);  // u drawn first, then v: named, so in this order
    const double v = unoccluded.v(p) + rng->Normal(0.0, sigma);
    k->Set(p, static_cast<float>(u), static_cast<float>(v));
  }
  auto hide = [k](int first, int count) {
    for (int p = first; p < first + count; ++p) k->Hide(p);
  };
  if (Uniform(rng, 0.0, 1.0) < aug.both_hands_absent) {
    hide(keypoints::kLeftHandFirst, 2 * keypoints::kHandPoints);
  } else if (Uniform(rng, 0.0, 1.0) < aug.one_hand_absent) {
    hide(Uniform(rng, 0.0, 1.0) < 0.5 ? keypoints::kLeftHandFirst : keypoints::kRightHandFirst, keypoints::kHandPoints);
  }
  if (Uniform(rng, 0.0, 1.0) < aug.feet_absent) hide(K::kLBigToe, 6);
  if (Uniform(rng, 0.0, 1.0) < aug.face_absent) hide(K::kREye, 4);
}

bool SampleGenerator::Generate(std::uint64_t epoch, std::int64_t index, Sample* out) const {
  Random rng = Random::FromSeed(SplitMix64(options_.seed ^ SplitMix64(class_salt_ + 0x9E37 * (epoch + 1)) ^
                                           SplitMix64(static_cast<std::uint64_t>(index) * 0xA24BAED4963EE407ull)));
  const std::int64_t pose = PoseOfSample(epoch, index);
  out->pose = static_cast<int>(pose);
  const RootChannels& root = Root();
  const DetectorAugmentation& aug = options_.augmentation;
  std::array<double, canonical::kChannelCount> row;
  const auto source = library_->poses.row(pose);
  for (int attempt = 0; attempt < options_.max_attempts; ++attempt) {
    std::copy(source.data(), source.data() + canonical::kChannelCount, row.begin());
    row[root.rx] = Uniform(&rng, -orientation_.rx_limit, orientation_.rx_limit);
    row[root.rz] = Uniform(&rng, -orientation_.rz_limit, orientation_.rz_limit);
    row[root.ry] = WrapDegrees(orientation_.ry_center +
                               Uniform(&rng, -orientation_.ry_half_width, orientation_.ry_half_width));
    Camera lens = options_.camera;
    const Armature* body = &bodies_.front();
    double depth_max = options_.depth_max_mm;
    if (aug.enabled) {
      const double fov = Uniform(&rng, aug.fov_min_degrees, aug.fov_max_degrees) * M_PI / 180.0;
      lens.fx = lens.fy = std::max(lens.width, lens.height) / (2.0 * std::tan(fov / 2.0));
      body = &bodies_[rng.Below(static_cast<std::uint32_t>(bodies_.size()))];
      depth_max = aug.far_depth_mm;
    }
    // Drawn in this order (x, y, depth): as arguments of one call the order would be the compiler's.
    const double x = Uniform(&rng, 0.0, lens.width);
    const double y = Uniform(&rng, 0.0, lens.height);
    const double depth = Uniform(&rng, options_.depth_min_mm, depth_max);
    const Eigen::Vector3d world = CameraToWorld(lens.BackProject(x, y, depth));
    row[root.x] = world.x();
    row[root.y] = world.y();
    row[root.z] = world.z();
    if (RenderWith({&lens, body}, row.data(), out, &rng, true, true)) return true;
  }
  return false;
}

std::int64_t SampleGenerator::GenerateBatch(std::uint64_t epoch, std::int64_t first, std::int64_t count,
                                            float* inputs, double* targets, int threads) const {
  threads = std::max(1, threads);
  std::vector<std::int64_t> written(threads, 0);
  const std::int64_t per = (count + threads - 1) / threads;
  auto work = [&](int t) {
    Sample s;
    const std::int64_t begin = t * per, end = std::min(count, begin + per);
    std::int64_t w = begin;
    for (std::int64_t i = begin; i < end; ++i) {
      if (!Generate(epoch, first + i, &s)) continue;
      std::copy(s.input.begin(), s.input.end(), inputs + w * nsdm::kInputSize);
      std::copy(s.target.begin(), s.target.end(), targets + w * canonical::kChannelCount);
      ++w;
    }
    written[t] = w - begin;
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (std::thread& th : pool) th.join();
  // Compact the blocks of skipped samples, keeping index order.
  std::int64_t total = written[0];
  for (int t = 1; t < threads; ++t) {
    const std::int64_t begin = t * per;
    if (begin != total) {
      std::memmove(inputs + total * nsdm::kInputSize, inputs + begin * nsdm::kInputSize,
                   sizeof(float) * written[t] * nsdm::kInputSize);
      std::memmove(targets + total * canonical::kChannelCount, targets + begin * canonical::kChannelCount,
                   sizeof(double) * written[t] * canonical::kChannelCount);
    }
    total += written[t];
  }
  return total;
}

namespace {
constexpr char kSampleMagic[8] = {'M', 'N', 'S', 'A', 'M', 'P', 'L', 'E'};
constexpr std::uint32_t kSampleVersion = 1;

template <class T>
void Put(std::string* out, const T& v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof v);
}
}  // namespace

Status WriteSampleFile(const std::string& path, const std::vector<Sample>& samples) {
  static_assert(std::endian::native == std::endian::little, "sample files are little-endian");
  std::string out(kSampleMagic, 8);
  Put(&out, kSampleVersion);
  Put(&out, static_cast<std::uint32_t>(nsdm::kInputSize));
  Put(&out, static_cast<std::uint32_t>(canonical::kChannelCount));
  Put(&out, static_cast<std::uint64_t>(samples.size()));
  for (const Sample& s : samples) {
    out.append(reinterpret_cast<const char*>(s.input.data()), sizeof(float) * s.input.size());
    out.append(reinterpret_cast<const char*>(s.target.data()), sizeof(double) * s.target.size());
  }
  return WriteFileAtomically(path, out);
}

Result<std::vector<Sample>> ReadSampleFile(const std::string& path) {
  Result<std::string> data = ReadWholeFile(path);
  if (!data.ok()) return data.status();
  const std::string& d = *data;
  constexpr size_t kHeader = 8 + 4 + 4 + 4 + 8;
  if (d.size() < kHeader || std::memcmp(d.data(), kSampleMagic, 8) != 0) {
    return Status::Corrupt(path + ": not a mocapnet sample file (bad magic)");
  }
  std::uint32_t version, input_size, target_size;
  std::uint64_t count;
  std::memcpy(&version, d.data() + 8, 4);
  std::memcpy(&input_size, d.data() + 12, 4);
  std::memcpy(&target_size, d.data() + 16, 4);
  std::memcpy(&count, d.data() + 20, 8);
  if (version != kSampleVersion) return Status::Corrupt(path + ": unsupported sample file version " + std::to_string(version));
  if (input_size != nsdm::kInputSize || target_size != canonical::kChannelCount) {
    return Status::Corrupt(path + ": sample sizes " + std::to_string(input_size) + "/" + std::to_string(target_size) +
                           " do not match this build's " + std::to_string(nsdm::kInputSize) + "/" +
                           std::to_string(canonical::kChannelCount));
  }
  const size_t per = sizeof(float) * input_size + sizeof(double) * target_size;
  if (count > (d.size() - kHeader) / per || d.size() != kHeader + count * per) {
    return Status::Corrupt(path + ": file length does not match its " + std::to_string(count) + " samples");
  }
  std::vector<Sample> samples(count);
  const char* p = d.data() + kHeader;
  for (Sample& s : samples) {
    std::memcpy(s.input.data(), p, sizeof(float) * input_size);
    p += sizeof(float) * input_size;
    std::memcpy(s.target.data(), p, sizeof(double) * target_size);
    p += sizeof(double) * target_size;
    for (float v : s.input) {
      if (!std::isfinite(v)) return Status::Corrupt(path + ": non-finite input value");
    }
    for (double v : s.target) {
      if (!std::isfinite(v)) return Status::Corrupt(path + ": non-finite target value");
    }
  }
  return samples;
}

}  // namespace mocapnet
