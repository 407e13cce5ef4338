// PoseModel: the trained ensembles of one lambda, their files, and how
// network outputs map to BVH channels.
//
// A model holds
//   * the orientation encoder (the paper's class A): one 4-stage encoder on
//     the 749 inputs whose two outputs are sin and cos of the root heading ry,
//     so the +-180 degree wrap cannot hurt it; its heading picks the class;
//   * one PoseClass per heading sector (classes B and C by default): a bank
//     of 4-stage angle encoders, one per channel that varies in the training
//     data, each regressing (sin, cos) of its angle (degrees = atan2), and a
//     bank of three 3-stage encoders on the raw (u, v, visibility) inputs for
//     the root position; channels without an encoder keep a constant value;
//   * per network, the input standardization (mean, 1/std per input).
// Root position targets (RootTarget) are x/z - u_midhip, y/z - v_midhip and
// 1000/z in camera coordinates (mm): the hip's image position is observed, so
// the network only learns the small offset from it, and inverse depth is
// proportional to the person's size in the image.
//
// Files: a directory per lambda holding manifest.json (format
// "mocapnet-model", version 1: lambda, armature, channel names, classes,
// widths, file sizes and CRC-32C of each tensor file, training notes) and one
// tensor file per network group (A.mnt, B.mnt, ...; see tensor_file.h).
// Weights are stored as float16 (halving the files; Load widens them to
// float32 and holds them as the WeightKind it is given), everything else as
// float32. Load validates
// the manifest, the checksums, every shape against the manifest and the
// armature, and refuses any mismatch with a message naming the file.
//
// Thread safety: immutable after Load; share one instance (shared_ptr) among
// any number of threads.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "mocapnet/armature.h"
#include "mocapnet/mlp_bank.h"
#include "mocapnet/nsdm.h"
#include "mocapnet/status.h"

namespace mocapnet {

// Hidden widths for lambda: round(749 / (3.4 lambda)) for angle and
// orientation encoders (3 hidden layers), round(171 / (0.8 lambda)) for the
// root position encoders (2 hidden layers). Parameters per angle encoder:
// 263 k at lambda 1.0, 154 k at 1.5, 107 k at 2.0, 66 k at 3.0 (the paper:
// about 270 k, 170 k, -, 70 k).
int AngleHiddenWidth(double lambda);
int PositionHiddenWidth(double lambda);
MlpBankShape AngleBankShape(int encoders, double lambda);
MlpBankShape PositionBankShape(double lambda);
inline constexpr double kOrientationLambda = 0.8;  // the paper's class A
// The lambdas a command line or a request may ask for, and the one used
// when none is asked for (the paper's choice, the more accurate model).
inline constexpr double kMinLambda = 0.1, kMaxLambda = 10, kDefaultLambda = 1.0;

// Per-input standardization: x' = (x - mean) * inv_std.
struct InputScaler {
  std::vector<float> mean, inv_std;
  void Apply(const float* in, float* out) const;  // nsdm::kInputSize values
};

// Encodes / decodes the root position (see the header comment).
std::array<float, 3> EncodeRootTarget(const double* channels, float u_midhip, float v_midhip);
void DecodeRootTarget(const float* target, float u_midhip, float v_midhip, double* channels);

struct PoseClass {
  std::string name;
  double ry_center = 0, ry_half_width = 180;  // heading sector, degrees
  InputScaler scaler;
  std::vector<int> angle_channels;  // canonical channel of each angle encoder
  MlpBank angles;                   // angle_channels.size() x [749, h, h, h, 2]
  MlpBank position;                 // 3 x [171, h', h', 1] on the scaled raw inputs
  std::array<float, 3> position_mean{}, position_std{1, 1, 1};
  std::array<double, canonical::kChannelCount> constants{};  // channels without encoder

  // How far heading `ry_degrees` lies outside this class's sector, in
  // degrees along the circle (0 inside it).
  double DegreesOutside(double ry_degrees) const;
};

struct OrientationModel {
  InputScaler scaler;
  MlpBank heading;  // 1 x [749, h, h, h, 2]: sin, cos of ry
};

struct TrainingNotes {
  std::string json = "{}";  // free-form JSON object recorded in the manifest
};

class PoseModel {
 public:
  PoseModel(double lambda, OrientationModel orientation, std::vector<PoseClass> classes, TrainingNotes notes);

  // `weights`: how the banks hold their weights (mlp_bank.h, WeightKind);
  // the files' float16 weights are widened to float32 and converted at load.
  static Result<std::shared_ptr<const PoseModel>> Load(const std::string& directory,
                                                       WeightKind weights = WeightKind::kFloat32);
  // Writes the directory (created if needed); files are replaced atomically.
  Status Save(const std::string& directory) const;

  double lambda() const { return lambda_; }
  const OrientationModel& orientation() const { return orientation_; }
  const std::vector<PoseClass>& classes() const { return classes_; }
  const TrainingNotes& notes() const { return notes_; }
  // The class whose sector centre is nearest heading `ry_degrees` (on the
  // circle): the class the estimator uses unless the caller forces one.
  int ClassOfHeading(double ry_degrees) const;
  // Parameters of every network of the model.
  int64_t ParameterCount() const;

 private:
  double lambda_;
  OrientationModel orientation_;
  std::vector<PoseClass> classes_;
  TrainingNotes notes_;
};

}  // namespace mocapnet
