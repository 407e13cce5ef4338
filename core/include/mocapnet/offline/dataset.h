// Training data: the paper's randomization, projection and self-occlusion
// (section 3, "Preparing the training and test data", "Data augmentation").
//
// A PoseLibrary holds canonical motion rows read from CMU motion files
// (daz-friendly BVH, or other conventions retargeted), in millimetres. A
// SampleGenerator turns pose k of an epoch into one training sample:
//   1. perturb r/l shoulder, elbow, hand, hip, knee and foot rotations by a
//      uniform amount of at most +-perturb_degrees on each channel;
//   2. replace the root rotation by one drawn for the orientation class
//      (rx, rz uniform in +-35 deg, ry uniform in the class's heading range);
//   3. place the root at a random image point (x in [0, W], y in [0, H]) and
//      depth d in [1000, 5500] mm: X = (x - cx) d / fx, Y = (y - cy) d / fy,
//      Z = d in camera coordinates (see camera.h for the world frame);
//   4. project every observable point (keypoints.h); a sample with any point
//      outside the image or behind the camera is dropped and drawn again;
//   5. mark self-occluded points invisible (see Occlusion);
//   6. detector realism: Gaussian pixel noise with sigma drawn uniformly in
//      [0, max_noise_pixels] per sample (scaled to the frame: max_noise_pixels
//      is for a 1920-wide frame), and each visible point except neck and
//      midhip dropped with probability drop_probability;
//   6b. with DetectorAugmentation enabled (`mocapnet train`'s default), what
//      real detectors give and the clean render does not (see the struct):
//      missing hands, feet and face points, hidden joints reported at a
//      guessed position, other lenses, other body proportions, far people;
//   7. output the network input (nsdm.h, 749 floats) and the target: the 132
//      channels of the posed armature, root position in mm (world frame,
//      camera at the origin) and the sampled root rotation.
// Each pose is used `repeats` (3) times per epoch, randomized differently,
// in an order shuffled per epoch.
//
// Determinism: sample i of epoch e depends only on (seed, class, e, i), never
// on the thread that computes it, so any thread count gives the same data.
//
// Thread safety: PoseLibrary and SampleGenerator are immutable after
// construction; Generate may be called from many threads at once.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "mocapnet/bvh.h"
#include "mocapnet/camera.h"
#include "mocapnet/keypoints.h"
#include "mocapnet/nsdm.h"
#include "mocapnet/proportions.h"
#include "mocapnet/status.h"
#include "mocapnet/offline/random.h"

namespace mocapnet {

// A heading range, in degrees: ry in [ry_center - ry_half_width, ry_center + ry_half_width].
struct OrientationClass {
  std::string name;
  double ry_center = 0;
  double ry_half_width = 180;
  double rx_limit = 35;
  double rz_limit = 35;
};

// Class A: every heading. With classes = 2, sector 0 is the paper's class B
// (back, ry in [-90, 90]) and sector 1 its class C (front, centred on 180).
// More classes split the circle into equal sectors centred on k * 360 / n.
OrientationClass ClassA();
std::vector<OrientationClass> HeadingSectors(int classes);
// The sector (0 .. classes-1) whose range holds heading `ry_degrees`.
int SectorOf(double ry_degrees, int classes);

// Wraps an angle to (-180, 180].
double WrapDegrees(double degrees);

// Turns a canonical row's root rotation by `heading` degrees about the world
// vertical (R' = Ry(heading) R) and writes it back as the hip's Z, Y, X
// channels (R = Rz Ry Rx), choosing of the two Euler solutions the upright
// one (small Z and X, any Y): the form the training generator uses, so Y is
// the heading class A learnt. (Adding the heading to the Y channel is not a
// turn unless Z is 0, and CMU files often store a person facing backwards
// as Z and X near 180.) The root position is left alone.
void TurnRootAboutVertical(double heading, double* row);

struct PoseLibrary {
  std::vector<std::string> clip_names;   // one per source file
  std::vector<int> clip_first_pose;      // index of each clip's first pose
  std::vector<double> clip_pose_interval;  // seconds between consecutive poses of each clip (true frame rate)
  MotionMatrix poses;                    // canonical rows, positions in mm
  int pose_count() const { return static_cast<int>(poses.rows()); }
};

struct LibraryOptions {
  int stride = 4;  // keep every stride-th frame of a 120 fps file (files at other rates: as far apart in time)
  // Files whose name (without directory) starts with one of these are treated
  // as 60 fps captures whose header says 120 (CMU subjects 60 and 61): their
  // stride is halved so that the kept poses are as far apart in time.
  std::vector<std::string> sixty_fps_prefixes = {"60_", "61_"};
};
inline constexpr double kSixtyFpsFrameTime = 1.0 / 60;
inline constexpr double kCmuFrameTime = 1.0 / 120;  // the capture rate LibraryOptions::stride is for

// Reads motion files of any convention retarget.h knows (ReadCanonicalClip):
// daz-friendly BVH (the canonical hierarchy; lengths converted with
// canonical::kMillimetresPerDazUnit), cgspeed Motionbuilder- and
// 3dsMax-friendly BVH and CMU AMC (with the ASF beside it), the latter
// retargeted to the canonical armature on load; the convention is detected
// from the joint names. A first frame whose root rotation is exactly zero is
// the T-pose that cgspeed prepends, and is skipped. The joints a retargeted
// clip leaves at rest (fingers, eyes, collars, buttocks) take the mean value
// the library's daz clips hold there (a constant pose), so that those
// channels stay constant over the library.
Result<PoseLibrary> LoadPoseLibrary(const std::vector<std::string>& paths, const LibraryOptions& options);

// Reads a split list: lines "train <path>" / "validation <path>" / "exclude <path>"
// ('#' starts a comment), paths relative to `root`. Returns the files of
// `which` ("train" or "validation") that exist and are not excluded.
Result<std::vector<std::string>> ReadSplitList(const std::string& list_path, const std::string& root,
                                               const std::string& which);

// Self-occlusion. A point is hidden when (a) it lies behind the torso: its
// projection falls inside the projected shoulders-hips quad and it is more
// than torso_margin_mm behind the quad's surface along its camera ray; or
// (b) it lies behind an occluding sphere: its projection is within the
// sphere's projected radius and it is farther from the camera than the
// sphere's centre by more than a quarter of the radius (so the near ear of a
// frontal head stays visible). Spheres (radius in mm): the head (centred
// between the ears) 95, which hides the face of a person seen from behind;
// shoulders 60; elbows 50; wrists 45; hip joints 80; knees 60; ankles 50.
// A sphere does not hide its own point, nor the hand points of its own
// wrist. Neck and midhip are never hidden: detectors synthesize them from
// the shoulders and hips, and without them no NSDM can be computed.
struct OcclusionOptions {
  bool enabled = true;
  double torso_margin_mm = 40;
  double head_radius_mm = 95;
  double shoulder_radius_mm = 60;
  double elbow_radius_mm = 50;
  double wrist_radius_mm = 45;
  double hip_radius_mm = 80;
  double knee_radius_mm = 60;
  double ankle_radius_mm = 50;
};

// Augmentation modelled on what detectors output (the robust-training
// issue). Per sample, in this order:
//   * lens: the field of view across the frame's longer side is drawn
//     uniformly in [fov_min_degrees, fov_max_degrees] (phones 65-75 deg,
//     action cameras wider); the root is placed and the sample kept in frame
//     with that lens. The network input is in normalized camera coordinates,
//     so a lens changes what the network sees only through perspective: a
//     wide lens lets a person stand nearer and further off the axis;
//   * person size: the depth is drawn in [depth_min_mm, far_depth_mm] (far,
//     small people as well as near ones);
//   * proportions: the pose is rendered with one of proportion_variants
//     armatures whose segment lengths (proportions.h: spine, neck, shoulder
//     and hip width, upper arm, forearm, thigh, shin) are the canonical ones times a factor
//     drawn uniformly in [1 - proportion_spread, 1 + proportion_spread], left
//     and right alike; the target stays the canonical channels;
//   * hidden joints reported: each point self-occlusion hides is, with
//     probability hidden_reported, kept at a guessed position (its true
//     position plus Gaussian noise of guess_sigma_torso 2D torso lengths),
//     as detectors often do instead of leaving it out;
//   * layouts: both hands absent with probability both_hands_absent (most
//     users have no hand detector); otherwise one hand (either) absent with
//     probability one_hand_absent; the six BODY25 foot points absent with
//     probability feet_absent (COCO-17/18 layouts); eyes and ears absent
//     with probability face_absent.
// The default values are the shipped models' recipe (models/README.md
// measures their effect).
struct DetectorAugmentation {
  bool enabled = false;
  double fov_min_degrees = 40;
  double fov_max_degrees = 90;
  double far_depth_mm = 8000;
  double proportion_spread = 0.12;
  int proportion_variants = 64;
  double hidden_reported = 0.3;
  double guess_sigma_torso = 0.08;
  double both_hands_absent = 0.5;
  double one_hand_absent = 0.2;
  double feet_absent = 0.3;
  double face_absent = 0.1;
};

struct GeneratorOptions {
  Camera camera = Camera::ForFrame(1920, 1080);
  double depth_min_mm = 1000;
  double depth_max_mm = 5500;
  double perturb_degrees = 5;
  int repeats = 3;
  OcclusionOptions occlusion;
  double max_noise_pixels = 10;   // per 1920 pixels of frame width; 0 = exact projections
  double drop_probability = 0.05;
  int max_attempts = 200;         // placements tried before a pose is given up
  DetectorAugmentation augmentation;
  // Without augmentation: every sample rendered through the canonical
  // armature with these proportions (proportions.h) instead of the canonical
  // lengths; the target stays the canonical channels. `mocapnet eval
  // --render-proportions`.
  BodyProportions body;
  std::uint64_t seed = 1;
};

// One sample: the projected keypoints (for files and tests), the network
// input and the target row.
struct Sample {
  Keypoints2D keypoints;
  std::array<float, nsdm::kInputSize> input;
  std::array<double, canonical::kChannelCount> target;
  int pose = -1;  // index in the library
};

class SampleGenerator {
 public:
  SampleGenerator(const PoseLibrary* library, GeneratorOptions options, OrientationClass orientation,
                  std::uint64_t class_salt);

  // Samples in one epoch: pose_count * repeats.
  std::int64_t epoch_size() const;

  // Fills `out` with sample `index` of `epoch`. Returns false only if the
  // pose could not be placed in frame after max_attempts tries (then `out`
  // is unspecified and the caller should skip it).
  bool Generate(std::uint64_t epoch, std::int64_t index, Sample* out) const;

  // Generates a pose placed with a given root rotation and position (world,
  // mm): steps 1 and 3 replaced by the caller's values. For tests and for
  // writing files. Returns false if a point falls outside the image.
  bool Render(const double* row, Sample* out, offline::Random* rng, bool perturb, bool realism) const;

  // Fills samples [first, first + count) of `epoch` into inputs (count x 749,
  // row-major) and targets (count x 132, row-major) using `threads` threads.
  // Returns the number written (skipped samples are compacted out).
  std::int64_t GenerateBatch(std::uint64_t epoch, std::int64_t first, std::int64_t count, float* inputs,
                             double* targets, int threads) const;

  const GeneratorOptions& options() const { return options_; }
  const OrientationClass& orientation() const { return orientation_; }

 private:
  // What one sample is rendered with: the lens and the body.
  struct Setup {
    const Camera* camera;
    const Armature* armature;
  };
  std::int64_t PoseOfSample(std::uint64_t epoch, std::int64_t index) const;
  bool RenderWith(const Setup& setup, const double* row, Sample* out, offline::Random* rng, bool perturb,
                  bool realism) const;
  void Augment(const Keypoints2D& unoccluded, offline::Random* rng, Keypoints2D* k) const;

  const PoseLibrary* library_;
  GeneratorOptions options_;
  OrientationClass orientation_;
  std::uint64_t class_salt_;
  std::vector<Armature> bodies_;  // proportion variants (augmentation), else the one body of options.body
};

// Marks occluded points of `points` invisible, given their 3D camera
// coordinates (see OcclusionOptions).
void ApplySelfOcclusion(const std::array<Eigen::Vector3d, keypoints::kPointCount>& camera_points,
                        const Camera& camera, const OcclusionOptions& options, Keypoints2D* points);

// Binary sample files: little-endian; magic "MNSAMPLE", uint32 version (1),
// uint32 input size, uint32 target size, uint64 count, then per sample the
// input as float32 and the target as float64.
Status WriteSampleFile(const std::string& path, const std::vector<Sample>& samples);
Result<std::vector<Sample>> ReadSampleFile(const std::string& path);

}  // namespace mocapnet
