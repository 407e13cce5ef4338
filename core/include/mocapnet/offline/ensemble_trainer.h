// Trains a PoseModel (one lambda): the orientation encoder (class A) and
// one ensemble per heading sector, from the dataset generator.
//
// Per network group (A, then each class in turn):
//   * which channels get an encoder: every rotation channel whose standard
//     deviation over the training poses exceeds min_channel_std_degrees, plus
//     the root rotation (randomized by the generator); the others are stored
//     as their training mean;
//   * input standardization and root-position target statistics from
//     statistics_samples generated samples;
//   * a fixed validation set generated from the validation motion;
//   * epochs of fresh samples (the generator re-randomizes every epoch),
//     mini-batches of `batch`, both banks of a class trained side by side;
//   * after each epoch: validation loss, per-encoder early stopping
//     (min_delta 0.001 over 5 epochs; the best weights are kept, not the
//     last), a progress line, and a checkpoint in checkpoint_dir from which
//     a restarted run resumes (only on the same training and validation
//     motion: a checkpoint of other motion is refused with InvalidArgument);
//   * stops at max_epochs, when every encoder has stopped, or when the
//     group's time budget is spent.
// With warm_start, class k's encoders start from class k-1's trained weights
// (the nearest already-trained neighbour: same channel, adjacent heading).
//
// Thread safety: one call at a time; uses `threads` threads internally.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "mocapnet/offline/dataset.h"
#include "mocapnet/offline/early_stopping.h"
#include "mocapnet/offline/mlp_trainer.h"
#include "mocapnet/pose_model.h"

namespace mocapnet {

// How angle encoders represent their angle. kSinCos is the product; kDegrees
// (one output, degrees / 180) exists to measure what the +-180 wrap costs:
// a kDegrees run trains and reports but returns no model.
enum class AngleEncoding { kSinCos, kDegrees };

struct EnsembleTrainingOptions {
  double lambda = 1.0;
  int classes = 2;
  int batch = 256;
  offline::TrainerOptions optimizer = offline::TrainerOptions::Adam(1e-3f);
  int max_epochs = 30;
  double minutes_per_group = 30;  // time budget of A and of each class
  double orientation_minutes = -1;  // budget of A if >= 0, else minutes_per_group
  std::int64_t samples_per_epoch = 0;  // 0: the generator's epoch (poses x repeats)
  int validation_samples = 4096;
  int statistics_samples = 8192;
  double min_channel_std_degrees = 0.05;
  bool warm_start = true;
  offline::EarlyStoppingOptions early_stopping;  // min_delta 0.001 over patience 5 epochs
  // The learning rate is multiplied by lr_plateau_factor (1 = never) after
  // lr_plateau_epochs epochs in which the mean validation loss fell by less
  // than 1 %, down to 1/64 of the initial rate.
  double lr_plateau_factor = 0.5;
  int lr_plateau_epochs = 2;
  GeneratorOptions generator;
  std::string checkpoint_dir;  // empty: no checkpoints
  std::string orientation_from;  // a model directory whose class A is reused
  // Fine-tuning: a model directory of the same lambda and channels whose
  // weights and input statistics every group starts from (class A too,
  // unless orientation_from is set). A checkpoint, if there is one, still
  // takes precedence. Empty: start from random weights.
  std::string init_from;
  AngleEncoding angle_encoding = AngleEncoding::kSinCos;
  std::function<void(const std::string&)> progress;  // one line per call
};

// Channels that get an angle encoder (see the header comment).
std::vector<int> VaryingChannels(const PoseLibrary& library, double min_std_degrees);

// Returns a null model (and OK) for an AngleEncoding::kDegrees measurement.
Result<std::shared_ptr<const PoseModel>> TrainPoseModel(const PoseLibrary& train, const PoseLibrary& validation,
                                                        const EnsembleTrainingOptions& options);

}  // namespace mocapnet
