// EncoderNet: one encoder's forward and backward pass, the arithmetic core
// of MlpTrainer (mlp_trainer.h), and the alpha-dropout constants it uses.
//
// NETWORK (identical to MlpBank): widths [D_in, h1, .., hK, D_out], SELU on
// hidden layers, linear output. MlpTrainer uses Scalar = float; Scalar =
// double exists so tests can check gradients by finite differences.
//
// The DROPOUT and LOSS definitions are those of mlp_trainer.h.
//
// Thread safety: an EncoderNet holds its scratch buffers, so one thread uses
// it at a time; AlphaDropout is a plain value. Internal, not a stable API.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace mocapnet::offline::internal {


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

}  // namespace mocapnet::offline::internal
