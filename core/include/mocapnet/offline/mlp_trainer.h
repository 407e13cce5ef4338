// MlpTrainer: trains all encoders of an MlpBank together (offline only).
//
// The bank's E encoders share one input but are otherwise independent
// networks with independent losses, so one training step is E independent
// forward/backward/update computations on the same mini-batch. They run on a
// small pool of std::threads (TrainerOptions::num_threads, 2 by default);
// each thread owns its forward/backward scratch, each encoder is processed
// start to finish by one thread, and each encoder has its own random stream,
// so the result does not depend on the thread count or on scheduling.
// Its parts are units of their own: the arithmetic of one encoder
// (encoder_net.h), the threads (thread_pool.h), the random streams
// (random.h) and early stopping (early_stopping.h); checkpoints are
// mlp_trainer_checkpoint.cpp.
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
// Biases start at zero. Normal deviates come from offline/random.h (each
// encoder's own stream), not <random> distributions, so they are the same on
// every standard library.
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

}  // namespace mocapnet::offline
