// MlpTrainer: trains all encoders of an MlpBank together (offline only).
//
// The bank's E encoders share one input but are otherwise independent
// networks with independent losses, so one training step is E independent
// forward/backward/update computations on the same mini-batch. They run on a
// small pool of std::threads (TrainerOptions::num_threads, 2 by default);
// each thread owns its forward/backward scratch, each encoder is processed
// start to finish by one thread, and each encoder has its own random stream,
// so the result does not depend on the thread count or on scheduling.
//
// NETWORK (identical to MlpBank): widths [D_in, h1, .., hK, D_out], SELU on
// hidden layers, linear output, float32 parameters and arithmetic.
//
// INITIALISATION: LeCun-normal, truncated. Each weight of a layer with fan-in
// n is drawn from N(0, s^2) and redrawn while |w| > 2 s, with
//   s = sqrt(1/n) / 0.87962566103423978   (init_variance_correction = true,
//       the default, Keras' VarianceScaling('truncated_normal') semantics: the
//       truncated distribution then has variance exactly 1/n, which is what
//       self-normalisation assumes), or
//   s = sqrt(1/n)                          (init_variance_correction = false:
//       the literal "stddev sqrt(1/fan_in), cut at 2 stddev"; the resulting
//       variance is 0.774/n).
// Biases start at zero. Normal deviates come from this file's own PCG32 +
// Box-Muller, not <random> distributions, so they are the same on every
// standard library.
//
// DROPOUT: alpha-dropout (Klambauer et al. 2017, the SELU-correct form, as
// Keras AlphaDropout) with rate q = dropout_rate on the output of every
// hidden layer. During training each unit is kept with probability 1-q and
// otherwise set to alpha' = -kSeluLambda*kSeluAlpha, then the affine map
// a*x + b with a = ((1-q)(1 + q alpha'^2))^-1/2, b = -a alpha' q restores
// zero mean / unit variance. dropout_rate = 0 disables it. Masks are drawn
// only inside TrainBatch; at evaluation (Evaluate, Predict, ExportBank) no
// unit is dropped and the layer is replaced, per alpha_dropout_eval, by
//   kExpectation (default): its expectation given the input,
//       E[a*(k h + (1-k) alpha') + b | h] = a (1-q) h   (the constant terms
//       cancel exactly), i.e. a fixed scale s = a(1-q) (0.7031 for q = 0.2).
//       parameters() / ExportBank fold s into the next layer's weights, so
//       the exported MlpBank is a plain SELU MLP computing what Evaluate
//       scores; training_parameters() are the unscaled weights the optimizer
//       updates. This is the classic weight-scaling inference rule.
//   kIdentity: h unchanged, as Keras' AlphaDropout does at inference. The
//       next layer then sees inputs 1/s = 1.42x larger than their training-
//       time mean; on the regression test in mlp_trainer_test.cpp the same
//       trained weights score a validation MSE 30-70x worse than with
//       kExpectation (worse than predicting the mean), so it is offered only
//       for Keras parity.
//
// LOSS: per encoder e, a (weighted) mean squared error over its D_out
// outputs and the batch:
//   L_e = sum_{o,j} w_oj (y_oj - t_oj)^2 / sum_{o,j} w_oj
// with w = 1 when no weights are given (plain MSE, as Keras' 'mse'). Weights
// are >= 0 and have the shape of the targets; a weight 0 masks a target out.
// An encoder whose weights in the batch sum to 0 gets loss 0 and no update.
// (Keras' sample_weight divides by the batch size instead of sum w; the two
// agree when no weights are used.)
//
// OPTIMISERS (Keras semantics; moments start at zero; per-encoder step count):
//   RMSprop  ms = rho ms + (1-rho) g^2
//            p -= lr g / (sqrt(ms) + eps)            (Keras 2.x 'keras' package,
//                                                     the paper's era; default)
//            p -= lr g / sqrt(ms + eps)              (rmsprop_epsilon_inside_sqrt:
//                                                     tf.keras / Keras 3)
//            paper: lr 2.5e-5, rho 0.9, eps 1e-6 (TrainerOptions::Paper()).
//   Adam     m = b1 m + (1-b1) g;  v = b2 v + (1-b2) g^2;  t = step + 1
//            p -= lr sqrt(1-b2^t)/(1-b1^t) * m / (sqrt(v) + eps)
//            b1 0.9, b2 0.999, eps 1e-7 (Keras defaults; TrainerOptions::Adam()).
//
// EARLY STOPPING AND BEST WEIGHTS (per encoder), the intended recipe:
//   EarlyStopping es(E);                       // min_delta 0.001, patience 5
//   for each epoch:
//     for each mini-batch: trainer.TrainBatch(x, y, &loss);
//     trainer.Evaluate(x_val, y_val, &val);
//     es.Update(val);
//     for e: if (es.improved(e)) trainer.SnapshotBest(e);
//            if (es.stopped(e)) trainer.SetActive(e, false);   // freeze it
//     if (es.all_stopped()) break;
//   for e: trainer.RestoreBest(e);   bank = trainer.ExportBank();
// Warm start: CopyEncoder(src, dst) starts encoder dst from encoder src's
// weights (same widths by construction), SetEncoderParameters() from an
// encoder of another bank.
//
// CHECKPOINTS: SaveState/LoadState store weights, optimizer moments, step
// counts, random-stream states, active flags and best snapshots in a tensor
// file (tensor_file.h). Training continued after LoadState produces exactly
// the bits uninterrupted training would have produced (given the same
// batches and options). Hyper-parameters are not restored: the loading
// trainer's options apply (the optimizer kind must match).
//
// DETERMINISM: same shape, options (num_threads excepted) and batches =>
// bit-identical weights, losses and checkpoints, on the same build and CPU
// (Eigen's GEMM blocking depends on the cache sizes it detects).
//
// THREAD SAFETY: an MlpTrainer is not thread-safe; call it from one thread
// at a time (it uses its own worker threads internally). Exported MlpBanks
// are independent of the trainer. EarlyStopping is a plain value.
//
// DATA LAYOUT: matrices are ConstMatrixView / MatrixView (mlp_bank.h),
// column-major, one column per sample: X is D_in x B, targets and weights
// are (E*D_out) x B with encoder e's targets at rows e*D_out .. e*D_out +
// D_out - 1 (the MlpBank output layout). Values must be finite (non-finite
// data yields NaN losses; nothing else is checked per batch for speed).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mocapnet/mlp_bank.h"
#include "mocapnet/status.h"
#include "mocapnet/tensor_file.h"

namespace mocapnet::offline {

enum class Optimizer : int32_t {
  kRmsprop = 1,
  kAdam = 2,
};

// How alpha-dropout layers act at evaluation (see DROPOUT).
enum class AlphaDropoutEval : int32_t {
  kExpectation = 1,  // scale by a(1-q), folded into the exported weights
  kIdentity = 2,     // Keras AlphaDropout inference behaviour
};

struct TrainerOptions {
  Optimizer optimizer = Optimizer::kRmsprop;
  float learning_rate = 2.5e-5f;
  float rmsprop_rho = 0.9f;
  float rmsprop_epsilon = 1e-6f;
  bool rmsprop_epsilon_inside_sqrt = false;
  float adam_beta1 = 0.9f;
  float adam_beta2 = 0.999f;
  float adam_epsilon = 1e-7f;
  float dropout_rate = 0.2f;  // alpha-dropout after every hidden layer; 0 = off
  AlphaDropoutEval alpha_dropout_eval = AlphaDropoutEval::kExpectation;
  bool init_variance_correction = true;
  int num_threads = 2;     // >= 1; the calling thread is one of them
  uint64_t seed = 1;       // initial weights and dropout masks
  int eval_chunk = 1024;   // samples per internal chunk in Evaluate/Predict

  // The paper's settings: RMSprop, lr 2.5e-5, rho 0.9, eps 1e-6, dropout 0.2.
  static TrainerOptions Paper() { return TrainerOptions{}; }
  // Adam with Keras defaults (lr 1e-3 unless given), dropout 0.2.
  static TrainerOptions Adam(float learning_rate = 1e-3f) {
    TrainerOptions o;
    o.optimizer = Optimizer::kAdam;
    o.learning_rate = learning_rate;
    return o;
  }
  // InvalidArgument for out-of-range values (lr > 0, 0 <= rho < 1,
  // eps > 0, 0 <= beta < 1, 0 <= dropout < 1, 1 <= threads <= 256,
  // eval_chunk >= 1).
  Status Validate() const;
};

class MlpTrainer {
 public:
  // A trainer for `shape` with freshly initialised weights (seeded).
  static Result<MlpTrainer> Create(const MlpBankShape& shape, const TrainerOptions& options);

  MlpTrainer(MlpTrainer&&) noexcept;
  MlpTrainer& operator=(MlpTrainer&&) noexcept;
  ~MlpTrainer();

  const MlpBankShape& shape() const;
  const TrainerOptions& options() const;
  // For learning-rate schedules; takes effect at the next TrainBatch.
  Status set_learning_rate(float learning_rate);

  // One optimisation step of every active encoder on the batch x (D_in x B),
  // y (E*D_out x B), optional weights (same dims as y). Writes the training
  // loss of each encoder (computed with dropout, before the update, as Keras
  // reports it) to losses[e]; frozen encoders get NaN. `losses` may be null.
  Status TrainBatch(ConstMatrixView x, ConstMatrixView y, std::vector<float>* losses);
  Status TrainBatch(ConstMatrixView x, ConstMatrixView y, ConstMatrixView weights,
                    std::vector<float>* losses);

  // Evaluation-mode (no dropout) loss of every encoder (frozen ones too) over
  // all columns of x, as defined under LOSS; mse->size() becomes E.
  Status Evaluate(ConstMatrixView x, ConstMatrixView y, std::vector<float>* mse);
  Status Evaluate(ConstMatrixView x, ConstMatrixView y, ConstMatrixView weights,
                  std::vector<float>* mse);
  // Evaluation-mode outputs, (E*D_out) x N like MlpBank::Forward (computed
  // with Eigen, so equal to the exported bank's output to float rounding,
  // not bit for bit).
  Status Predict(ConstMatrixView x, MatrixView out);

  // Per-encoder control. Encoder indices outside [0, E) are InvalidArgument
  // (the accessors return false / -1 for them).
  Status SetActive(int encoder, bool active);  // inactive = frozen, not trained
  bool active(int encoder) const;
  int64_t step(int encoder) const;             // optimisation steps taken
  // Copies the encoder's current weights into its best snapshot.
  Status SnapshotBest(int encoder);
  // Copies the best snapshot back (InvalidArgument if there is none).
  // Optimizer moments and step count are kept as they are.
  Status RestoreBest(int encoder);
  bool has_best(int encoder) const;
  // Warm start: dst's weights become a copy of src's. With
  // copy_optimizer_state the moments and step count are copied too;
  // otherwise dst restarts them from zero. dst's best snapshot is cleared.
  Status CopyEncoder(int src, int dst, bool copy_optimizer_state = false);
  // Warm start from encoder `src` of other parameters (evaluated form, e.g.
  // a saved bank's) with the same widths; dst's optimizer state restarts
  // from zero and its best snapshot is cleared.
  Status SetEncoderParameters(int dst, const MlpBankParameters& from, int src);

  // PARAMETERS come in two forms. The evaluated form -- what Evaluate and
  // Predict compute, what an MlpBank must hold -- is the training weights
  // with the evaluation dropout scale s = eval_dropout_scale() folded into
  // the weights of layers 1..K (W_l <- s * W_l). The two forms are identical
  // when s == 1 (dropout_rate == 0 or alpha_dropout_eval == kIdentity).
  //
  // All encoders' current weights, evaluated form (bank layout): ready for
  // MlpBank::Create or Save.
  MlpBankParameters parameters() const;
  // All encoders' current weights as the optimizer holds them.
  MlpBankParameters training_parameters() const;
  // The dropout scale s applied at evaluation to every hidden layer's output
  // (1 when there is none).
  double eval_dropout_scale() const;
  // Replaces all weights (same shape) from the evaluated form (e.g. a saved
  // bank: layers 1..K are divided by s, which may move a weight by 1 ulp when
  // s != 1); resets moments, step counts and best snapshots.
  Status SetParameters(const MlpBankParameters& params);
  // The same from training weights (exact).
  Status SetTrainingParameters(const MlpBankParameters& params);
  // An inference bank: MlpBank::Create(parameters()).
  Result<MlpBank> ExportBank() const;

  // Checkpoint (see CHECKPOINTS). LoadState fails with InvalidArgument if
  // the file's shape or optimizer differ from this trainer's and with
  // Corrupt (naming the tensor) if it is malformed or holds non-finite values;
  // on failure the trainer is unchanged.
  Status SaveState(const std::string& path) const;
  Status LoadState(const std::string& path);

 private:
  struct Impl;
  explicit MlpTrainer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Per-encoder early stopping on a monitored loss (Keras EarlyStopping
// semantics, per encoder): an encoder stops once `patience` consecutive
// epochs have passed without the loss dropping below reference - min_delta
// (relative: below reference * (1 - min_delta)), where the reference is the
// loss of the last epoch that did clear that bar. Separately, improved(e)
// reports whether the latest loss is the lowest seen so far (strictly), i.e.
// when to snapshot the best weights -- so a small improvement still updates
// the best checkpoint even though it does not reset the patience counter.
// NaN never improves. Stopped encoders ignore further updates.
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

namespace internal {

// The alpha-dropout affine constants for drop rate q (see DROPOUT).
struct AlphaDropout {
  double alpha_p = 0, a = 1, b = 0;
  static AlphaDropout ForRate(double rate);
};

// One encoder's forward/backward pass, the arithmetic core of MlpTrainer
// (which uses Scalar = float). Exposed with Scalar = double so tests can
// check gradients by finite differences; not a stable API.
//
// Parameters follow one encoder's slice of the MlpBankParameters layout:
// w[l] row-major out_l x in_l, b[l] out_l. x is D_in x B (column-major,
// contiguous); t (targets) and sw (weights, may be null) are D_out x B with
// column stride ldt. keep, if not null, holds one 0/1 mask per hidden layer
// (keep[l] is h_{l+1} x B, column-major; 1 = kept) and enables alpha-dropout
// with `rate`; null means evaluation mode, where every hidden output is
// multiplied by eval_scale() (1 by default). Gradients (if grads is not null)
// are written, not accumulated. The return value is the loss L_e.
template <class Scalar>
class EncoderNet {
 public:
  struct Params {
    std::vector<const Scalar*> w, b;
  };
  struct Grads {
    std::vector<Scalar*> w, b;
  };

  explicit EncoderNet(std::vector<int> widths);
  ~EncoderNet();
  EncoderNet(EncoderNet&&) noexcept;
  EncoderNet& operator=(EncoderNet&&) noexcept;

  double LossAndGradients(const Params& p, const Scalar* x, int batch, const Scalar* t,
                          size_t ldt, const Scalar* sw, const uint8_t* const* keep, double rate,
                          const Grads* grads);
  // Evaluation-mode outputs into y (D_out x B, column stride ldy).
  void Predict(const Params& p, const Scalar* x, int batch, Scalar* y, size_t ldy);
  // sum of the target weights seen by the last LossAndGradients call.
  double last_weight_sum() const { return last_weight_sum_; }
  void set_eval_scale(double s) { eval_scale_ = s; }
  double eval_scale() const { return eval_scale_; }

 private:
  struct Buffers;
  std::vector<int> widths_;
  std::unique_ptr<Buffers> buf_;
  double last_weight_sum_ = 0;
  double eval_scale_ = 1;
};

extern template class EncoderNet<float>;
extern template class EncoderNet<double>;

}  // namespace internal

}  // namespace mocapnet::offline
