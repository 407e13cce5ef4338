// EarlyStopping: when to stop training each encoder of a bank and when its
// weights are the best so far (used with MlpTrainer, mlp_trainer.h, whose
// header shows the recipe).
//
// Per-encoder early stopping on a monitored loss (Keras EarlyStopping
// semantics, per encoder): an encoder stops once `patience` consecutive
// epochs have passed without the loss dropping below reference - min_delta
// (relative: below reference * (1 - min_delta)), where the reference is the
// loss of the last epoch that did clear that bar. Separately, improved(e)
// reports whether the latest loss is the lowest seen so far (strictly), i.e.
// when to snapshot the best weights -- so a small improvement still updates
// the best checkpoint even though it does not reset the patience counter.
// NaN never improves. Stopped encoders ignore further updates.
//
// Thread safety: a plain value.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "mocapnet/status.h"
#include "mocapnet/tensor_file.h"

namespace mocapnet::offline {

struct EarlyStoppingOptions {
  double min_delta = 0.001;  // in loss units (or a fraction if relative)
  int patience = 5;          // epochs
  bool relative = false;
};

class EarlyStopping {
 public:
  using Options = EarlyStoppingOptions;

  explicit EarlyStopping(int num_encoders) : EarlyStopping(num_encoders, Options()) {}
  EarlyStopping(int num_encoders, Options options);

  // Records one epoch; losses.size() must equal num_encoders.
  Status Update(std::span<const float> losses);

  // Accessors take e in [0, num_encoders()) (unchecked, like operator[]).
  int num_encoders() const { return static_cast<int>(best_.size()); }
  int epochs() const { return epochs_; }
  bool improved(int e) const { return improved_[e] != 0; }
  bool stopped(int e) const { return stopped_[e] != 0; }
  bool all_stopped() const;
  double best_loss(int e) const { return best_[e]; }
  int best_epoch(int e) const { return best_epoch_[e]; }  // -1 before any
  int wait(int e) const { return wait_[e]; }

  // Persist with a trainer checkpoint (any prefix; tensors are
  // "<prefix>early_stopping.*").
  Status AppendTo(TensorFileWriter* writer, std::string_view prefix = "") const;
  static Result<EarlyStopping> FromTensorFile(const TensorFile& file, std::string_view prefix = "");

 private:
  Options options_;
  int epochs_ = 0;
  std::vector<double> best_, reference_;
  std::vector<int32_t> best_epoch_, wait_;
  std::vector<uint8_t> improved_, stopped_;
};

}  // namespace mocapnet::offline
