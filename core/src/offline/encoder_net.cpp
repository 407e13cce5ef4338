#include "mocapnet/offline/encoder_net.h"

// GCC 12 reports its own AVX-512 intrinsic headers (reached through Eigen)
// as using an uninitialised pass-through operand (GCC PR 105593). Harmless.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <utility>

#include "mocapnet/mlp_bank.h"

namespace mocapnet::offline::internal {

namespace {

constexpr double kLambdaD = 1.0507009873554804934193349852946;
constexpr double kAlphaD = 1.6732632423543772848170429916717;

void SeluT(float* v, size_t n) { SeluInPlace(v, n); }
void SeluT(double* v, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    const double z = v[i];
    v[i] = z > 0 ? kLambdaD * z : kLambdaD * kAlphaD * std::expm1(z);
  }
}

}  // namespace

AlphaDropout AlphaDropout::ForRate(double rate) {
  AlphaDropout d;
  d.alpha_p = -kLambdaD * kAlphaD;
  d.a = 1.0 / std::sqrt((1.0 - rate) * (1.0 + rate * d.alpha_p * d.alpha_p));
  d.b = -d.a * d.alpha_p * rate;
  return d;
}

template <class Scalar>
struct EncoderNet<Scalar>::Buffers {
  using Mat = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  std::vector<Mat> h;   // hidden outputs after SELU (h_{l+1} x B)
  std::vector<Mat> d;   // after alpha-dropout (training only)
  std::vector<Mat> gh;  // d loss / d (input of layer l+1), per hidden layer
  Mat y;                // outputs (D_out x B)
  Mat gy;               // d loss / d y
};

template <class Scalar>
EncoderNet<Scalar>::EncoderNet(std::vector<int> widths)
    : widths_(std::move(widths)), buf_(std::make_unique<Buffers>()) {
  const size_t hidden = widths_.size() >= 2 ? widths_.size() - 2 : 0;
  buf_->h.resize(hidden);
  buf_->d.resize(hidden);
  buf_->gh.resize(hidden);
}
template <class Scalar>
EncoderNet<Scalar>::~EncoderNet() = default;
template <class Scalar>
EncoderNet<Scalar>::EncoderNet(EncoderNet&&) noexcept = default;
template <class Scalar>
EncoderNet<Scalar>& EncoderNet<Scalar>::operator=(EncoderNet&&) noexcept = default;

namespace {

template <class Scalar>
using MatT = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
template <class Scalar>
using RowMatT = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <class Scalar>
using VecT = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

// Forward pass; returns a pointer to the outputs (buffers.y).
template <class Scalar, class Buffers, class Params>
void ForwardPass(const std::vector<int>& widths, Buffers& bf, const Params& p, const Scalar* x,
                 int batch, const uint8_t* const* keep, double rate, double eval_scale) {
  const int L = static_cast<int>(widths.size()) - 1;
  const AlphaDropout ad = AlphaDropout::ForRate(rate);
  const Scalar da = static_cast<Scalar>(ad.a), db = static_cast<Scalar>(ad.b);
  const Scalar dropped = static_cast<Scalar>(ad.a * ad.alpha_p + ad.b);
  const Scalar* a = x;
  for (int l = 0; l < L; ++l) {
    const int in = widths[l], out = widths[l + 1];
    Eigen::Map<const RowMatT<Scalar>> W(p.w[l], out, in);
    Eigen::Map<const VecT<Scalar>> b(p.b[l], out);
    Eigen::Map<const MatT<Scalar>> A(a, in, batch);
    MatT<Scalar>& Z = (l < L - 1) ? bf.h[l] : bf.y;
    Z.resize(out, batch);
    Z.noalias() = W * A;
    Z.colwise() += b;
    if (l == L - 1) break;
    SeluT(Z.data(), static_cast<size_t>(Z.size()));
    if (keep != nullptr) {
      MatT<Scalar>& D = bf.d[l];
      D.resize(out, batch);
      const uint8_t* k = keep[l];
      const Scalar* hz = Z.data();
      Scalar* dd = D.data();
      for (Eigen::Index i = 0; i < Z.size(); ++i) dd[i] = k[i] ? da * hz[i] + db : dropped;
      a = D.data();
    } else if (eval_scale != 1.0) {
      MatT<Scalar>& D = bf.d[l];
      D.resize(out, batch);
      D.noalias() = Z * static_cast<Scalar>(eval_scale);
      a = D.data();
    } else {
      a = Z.data();
    }
  }
}

}  // namespace

template <class Scalar>
double EncoderNet<Scalar>::LossAndGradients(const Params& p, const Scalar* x, int batch,
                                            const Scalar* t, size_t ldt, const Scalar* sw,
                                            const uint8_t* const* keep, double rate,
                                            const Grads* grads) {
  Buffers& bf = *buf_;
  const int L = static_cast<int>(widths_.size()) - 1;
  const int d_out = widths_.back();
  ForwardPass<Scalar>(widths_, bf, p, x, batch, keep, rate, eval_scale_);

  // Loss.
  double sse = 0, wsum = 0;
  for (int j = 0; j < batch; ++j) {
    for (int o = 0; o < d_out; ++o) {
      const double w = sw ? static_cast<double>(sw[j * ldt + o]) : 1.0;
      const double e = static_cast<double>(bf.y(o, j)) - static_cast<double>(t[j * ldt + o]);
      sse += w * e * e;
      wsum += w;
    }
  }
  last_weight_sum_ = wsum;
  const double loss = wsum > 0 ? sse / wsum : 0.0;
  if (grads == nullptr) return loss;
  if (!(wsum > 0)) {
    for (int l = 0; l < L; ++l) {
      const size_t in = widths_[l], out = widths_[l + 1];
      std::fill(grads->w[l], grads->w[l] + in * out, Scalar(0));
      std::fill(grads->b[l], grads->b[l] + out, Scalar(0));
    }
    return loss;
  }

  // d loss / d y = 2 w (y - t) / sum w.
  const Scalar coef = static_cast<Scalar>(2.0 / wsum);
  bf.gy.resize(d_out, batch);
  for (int j = 0; j < batch; ++j) {
    for (int o = 0; o < d_out; ++o) {
      const Scalar w = sw ? sw[j * ldt + o] : Scalar(1);
      bf.gy(o, j) = coef * w * (bf.y(o, j) - t[j * ldt + o]);
    }
  }
  const AlphaDropout ad = AlphaDropout::ForRate(rate);
  const Scalar da = static_cast<Scalar>(ad.a);
  const Scalar lam = static_cast<Scalar>(kLambdaD);
  const Scalar lam_alpha = static_cast<Scalar>(kLambdaD * kAlphaD);
  MatT<Scalar>* g = &bf.gy;  // gradient w.r.t. the output of layer l
  for (int l = L - 1; l >= 0; --l) {
    const int in = widths_[l], out = widths_[l + 1];
    const bool scaled = keep != nullptr || eval_scale_ != 1.0;
    const Scalar* a_in = (l == 0) ? x : (scaled ? bf.d[l - 1].data() : bf.h[l - 1].data());
    Eigen::Map<const MatT<Scalar>> A(a_in, in, batch);
    Eigen::Map<RowMatT<Scalar>> gW(grads->w[l], out, in);
    Eigen::Map<VecT<Scalar>> gb(grads->b[l], out);
    gW.noalias() = (*g) * A.transpose();
    gb.noalias() = g->rowwise().sum();
    if (l == 0) break;
    Eigen::Map<const RowMatT<Scalar>> W(p.w[l], out, in);
    MatT<Scalar>& gi = bf.gh[l - 1];
    gi.resize(in, batch);
    gi.noalias() = W.transpose() * (*g);
    // Through alpha-dropout (d/dh = a for kept units, 0 for dropped ones)
    // and SELU (d/dz = lambda for h >= 0, h + lambda*alpha for h < 0,
    // TensorFlow's convention at 0).
    const Scalar* hv = bf.h[l - 1].data();
    Scalar* gv = gi.data();
    const uint8_t* k = keep ? keep[l - 1] : nullptr;
    const Scalar es = static_cast<Scalar>(eval_scale_);
    const bool eval_scaled = k == nullptr && eval_scale_ != 1.0;
    for (Eigen::Index i = 0; i < gi.size(); ++i) {
      Scalar v = gv[i];
      if (k) v = k[i] ? v * da : Scalar(0);
      if (eval_scaled) v = v * es;
      gv[i] = hv[i] < Scalar(0) ? v * (hv[i] + lam_alpha) : v * lam;
    }
    g = &gi;
  }
  return loss;
}

template <class Scalar>
void EncoderNet<Scalar>::Predict(const Params& p, const Scalar* x, int batch, Scalar* y,
                                 size_t ldy) {
  Buffers& bf = *buf_;
  ForwardPass<Scalar>(widths_, bf, p, x, batch, nullptr, 0.0, eval_scale_);
  const int d_out = widths_.back();
  for (int j = 0; j < batch; ++j) {
    for (int o = 0; o < d_out; ++o) y[j * ldy + o] = bf.y(o, j);
  }
}

template class EncoderNet<float>;
template class EncoderNet<double>;

}  // namespace mocapnet::offline::internal
