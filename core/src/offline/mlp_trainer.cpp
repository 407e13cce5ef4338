#include "mocapnet/offline/mlp_trainer.h"

// GCC 12 reports its own AVX-512 intrinsic headers (reached through Eigen)
// as using an uninitialised pass-through operand (GCC PR 105593). Harmless.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <limits>
#include <mutex>
#include <thread>
#include <utility>

namespace mocapnet::offline {

namespace {

constexpr double kLambdaD = 1.0507009873554804934193349852946;
constexpr double kAlphaD = 1.6732632423543772848170429916717;
// Standard deviation of N(0,1) truncated to [-2, 2].
constexpr double kTruncatedStddev = 0.87962566103423978;

using AVec = std::vector<float, Eigen::aligned_allocator<float>>;

// ------------------------------------------------------------ randomness

uint64_t SplitMix64(uint64_t* x) {
  uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// PCG32 (O'Neill, XSH-RR). Small, fast, trivially serialisable.
struct Pcg32 {
  uint64_t state = 0;
  uint64_t inc = 1;

  static Pcg32 ForEncoder(uint64_t seed, int encoder) {
    uint64_t x = seed ^ (0xD1B54A32D192ED03ull * (static_cast<uint64_t>(encoder) + 1));
    const uint64_t init_state = SplitMix64(&x);
    const uint64_t stream = SplitMix64(&x);
    Pcg32 r;
    r.inc = (stream << 1) | 1u;
    r.state = 0;
    r.Next();
    r.state += init_state;
    r.Next();
    return r;
  }
  uint32_t Next() {
    const uint64_t old = state;
    state = old * 6364136223846793005ull + inc;
    const uint32_t xorshifted = static_cast<uint32_t>(((old >> 18u) ^ old) >> 27u);
    const uint32_t rot = static_cast<uint32_t>(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
  }
  // Standard normal via Box-Muller (cosine branch only).
  double Normal() {
    const double u1 = (static_cast<double>(Next()) + 1.0) * (1.0 / 4294967296.0);  // (0, 1]
    const double u2 = static_cast<double>(Next()) * (1.0 / 4294967296.0);          // [0, 1)
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586476925286766559 * u2);
  }
};

// ----------------------------------------------------------- thread pool

// Runs fn(thread_index) on `size` threads (the caller is thread 0).
class ThreadPool {
 public:
  explicit ThreadPool(int size) : size_(size) {
    for (int i = 1; i < size_; ++i) workers_.emplace_back([this, i] { Loop(i); });
  }
  ~ThreadPool() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
      ++generation_;
    }
    start_cv_.notify_all();
    for (std::thread& t : workers_) t.join();
  }
  int size() const { return size_; }

  void Run(const std::function<void(int)>& fn) {
    if (size_ == 1) {
      fn(0);
      return;
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      job_ = &fn;
      pending_ = size_ - 1;
      ++generation_;
    }
    start_cv_.notify_all();
    fn(0);
    std::unique_lock<std::mutex> lock(mu_);
    done_cv_.wait(lock, [this] { return pending_ == 0; });
    job_ = nullptr;
  }

 private:
  void Loop(int index) {
    uint64_t seen = 0;
    for (;;) {
      const std::function<void(int)>* job = nullptr;
      {
        std::unique_lock<std::mutex> lock(mu_);
        start_cv_.wait(lock, [&] { return generation_ != seen; });
        seen = generation_;
        if (stop_) return;
        job = job_;
      }
      (*job)(index);
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (--pending_ == 0) done_cv_.notify_one();
      }
    }
  }

  const int size_;
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable start_cv_, done_cv_;
  uint64_t generation_ = 0;
  int pending_ = 0;
  bool stop_ = false;
  const std::function<void(int)>* job_ = nullptr;
};

// ------------------------------------------------------------- SELU (T)

void SeluT(float* v, size_t n) { SeluInPlace(v, n); }
void SeluT(double* v, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    const double z = v[i];
    v[i] = z > 0 ? kLambdaD * z : kLambdaD * kAlphaD * std::expm1(z);
  }
}

std::string LayerName(const char* kind, int l, const char* what) {
  return std::string(kind) + ".layer" + std::to_string(l) + "." + what;
}

}  // namespace

// ============================================================== internal

namespace internal {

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

}  // namespace internal

// ========================================================= TrainerOptions

Status TrainerOptions::Validate() const {
  auto bad = [](const std::string& m) { return Status::InvalidArgument("TrainerOptions: " + m); };
  if (optimizer != Optimizer::kRmsprop && optimizer != Optimizer::kAdam) {
    return bad("unknown optimizer");
  }
  if (!(learning_rate > 0) || !std::isfinite(learning_rate)) return bad("learning_rate must be > 0");
  if (!(rmsprop_rho >= 0 && rmsprop_rho < 1)) return bad("rmsprop_rho must be in [0, 1)");
  if (!(rmsprop_epsilon > 0)) return bad("rmsprop_epsilon must be > 0");
  if (!(adam_beta1 >= 0 && adam_beta1 < 1)) return bad("adam_beta1 must be in [0, 1)");
  if (!(adam_beta2 >= 0 && adam_beta2 < 1)) return bad("adam_beta2 must be in [0, 1)");
  if (!(adam_epsilon > 0)) return bad("adam_epsilon must be > 0");
  if (!(dropout_rate >= 0 && dropout_rate < 1)) return bad("dropout_rate must be in [0, 1)");
  if (alpha_dropout_eval != AlphaDropoutEval::kExpectation &&
      alpha_dropout_eval != AlphaDropoutEval::kIdentity) {
    return bad("unknown alpha_dropout_eval");
  }
  if (num_threads < 1 || num_threads > 256) return bad("num_threads must be in [1, 256]");
  if (eval_chunk < 1) return bad("eval_chunk must be >= 1");
  return Status::Ok();
}

// ============================================================ MlpTrainer

namespace {

struct EncoderState {
  std::vector<AVec> w, b;          // parameters, bank layout per layer
  std::vector<AVec> m1_w, m1_b;    // Adam m (unused by RMSprop)
  std::vector<AVec> m2_w, m2_b;    // RMSprop ms / Adam v
  std::vector<AVec> best_w, best_b;
  bool has_best = false;
  bool active = true;
  int64_t step = 0;
  Pcg32 rng;
};

struct ThreadState {
  explicit ThreadState(const std::vector<int>& widths) : net(widths) {}
  internal::EncoderNet<float> net;
  std::vector<AVec> gw, gb;
  std::vector<std::vector<uint8_t>> keep;
  std::vector<const uint8_t*> keep_ptrs;
};

void ZeroLike(const std::vector<AVec>& src, std::vector<AVec>* dst) {
  dst->resize(src.size());
  for (size_t i = 0; i < src.size(); ++i) (*dst)[i].assign(src[i].size(), 0.0f);
}

}  // namespace

struct MlpTrainer::Impl {
  Impl(const MlpBankShape& s, const TrainerOptions& o) : shape(s), opt(o), pool(o.num_threads) {
    for (int t = 0; t < o.num_threads; ++t) {
      threads.emplace_back(s.widths);
      threads.back().net.set_eval_scale(EvalScale());
    }
  }

  double EvalScale() const {
    if (opt.dropout_rate <= 0 || opt.alpha_dropout_eval == AlphaDropoutEval::kIdentity) return 1.0;
    return internal::AlphaDropout::ForRate(opt.dropout_rate).a * (1.0 - opt.dropout_rate);
  }

  MlpBankShape shape;
  TrainerOptions opt;
  std::vector<EncoderState> enc;
  std::vector<ThreadState> threads;
  ThreadPool pool;

  int L() const { return shape.num_layers(); }
  size_t WSize(int l) const { return static_cast<size_t>(shape.widths[l]) * shape.widths[l + 1]; }
  size_t BSize(int l) const { return static_cast<size_t>(shape.widths[l + 1]); }

  internal::EncoderNet<float>::Params ParamsOf(const EncoderState& e) const {
    internal::EncoderNet<float>::Params p;
    for (int l = 0; l < L(); ++l) {
      p.w.push_back(e.w[l].data());
      p.b.push_back(e.b[l].data());
    }
    return p;
  }

  void ResetOptimizer(EncoderState* e) const {
    ZeroLike(e->w, &e->m2_w);
    ZeroLike(e->b, &e->m2_b);
    if (opt.optimizer == Optimizer::kAdam) {
      ZeroLike(e->w, &e->m1_w);
      ZeroLike(e->b, &e->m1_b);
    } else {
      e->m1_w.clear();
      e->m1_b.clear();
    }
    e->step = 0;
  }

  void InitEncoder(int index, EncoderState* e) const {
    e->rng = Pcg32::ForEncoder(opt.seed, index);
    e->w.resize(L());
    e->b.resize(L());
    for (int l = 0; l < L(); ++l) {
      const double fan_in = shape.widths[l];
      const double s =
          std::sqrt(1.0 / fan_in) / (opt.init_variance_correction ? kTruncatedStddev : 1.0);
      e->w[l].resize(WSize(l));
      for (float& w : e->w[l]) {
        double z;
        do {
          z = e->rng.Normal();
        } while (std::abs(z) > 2.0);
        w = static_cast<float>(z * s);
      }
      e->b[l].assign(BSize(l), 0.0f);
    }
    ResetOptimizer(e);
    e->best_w.clear();
    e->best_b.clear();
    e->has_best = false;
    e->active = true;
  }

  // Runs fn(thread, encoder) for every encoder in `list`, dynamically
  // scheduled; each encoder is handled entirely by one thread.
  void ForEach(const std::vector<int>& list, const std::function<void(int, int)>& fn) {
    std::atomic<size_t> next{0};
    pool.Run([&](int tid) {
      for (;;) {
        const size_t i = next.fetch_add(1);
        if (i >= list.size()) return;
        fn(tid, list[i]);
      }
    });
  }

  void ApplyUpdate(EncoderState* e, const ThreadState& ts) const {
    const float lr = opt.learning_rate;
    auto rmsprop = [&](float* p, float* ms, const float* g, size_t n) {
      const float rho = opt.rmsprop_rho, one_minus = 1.0f - opt.rmsprop_rho;
      const float eps = opt.rmsprop_epsilon;
      if (opt.rmsprop_epsilon_inside_sqrt) {
        for (size_t i = 0; i < n; ++i) {
          const float gi = g[i];
          const float m = rho * ms[i] + one_minus * (gi * gi);
          ms[i] = m;
          p[i] -= lr * gi / std::sqrt(m + eps);
        }
      } else {
        for (size_t i = 0; i < n; ++i) {
          const float gi = g[i];
          const float m = rho * ms[i] + one_minus * (gi * gi);
          ms[i] = m;
          p[i] -= lr * gi / (std::sqrt(m) + eps);
        }
      }
    };
    const double t = static_cast<double>(e->step + 1);
    const float lr_t = static_cast<float>(
        lr * std::sqrt(1.0 - std::pow(static_cast<double>(opt.adam_beta2), t)) /
        (1.0 - std::pow(static_cast<double>(opt.adam_beta1), t)));
    auto adam = [&](float* p, float* m1, float* m2, const float* g, size_t n) {
      const float b1 = opt.adam_beta1, b2 = opt.adam_beta2;
      const float c1 = 1.0f - b1, c2 = 1.0f - b2, eps = opt.adam_epsilon;
      for (size_t i = 0; i < n; ++i) {
        const float gi = g[i];
        const float m = b1 * m1[i] + c1 * gi;
        const float v = b2 * m2[i] + c2 * (gi * gi);
        m1[i] = m;
        m2[i] = v;
        p[i] -= lr_t * m / (std::sqrt(v) + eps);
      }
    };
    for (int l = 0; l < L(); ++l) {
      if (opt.optimizer == Optimizer::kRmsprop) {
        rmsprop(e->w[l].data(), e->m2_w[l].data(), ts.gw[l].data(), WSize(l));
        rmsprop(e->b[l].data(), e->m2_b[l].data(), ts.gb[l].data(), BSize(l));
      } else {
        adam(e->w[l].data(), e->m1_w[l].data(), e->m2_w[l].data(), ts.gw[l].data(), WSize(l));
        adam(e->b[l].data(), e->m1_b[l].data(), e->m2_b[l].data(), ts.gb[l].data(), BSize(l));
      }
    }
    e->step += 1;
  }

  Status CheckEncoder(int e, const char* what) const {
    if (e < 0 || e >= shape.num_encoders) {
      return Status::InvalidArgument(std::string("MlpTrainer::") + what + ": encoder " +
                                     std::to_string(e) + " outside [0, " +
                                     std::to_string(shape.num_encoders) + ")");
    }
    return Status::Ok();
  }

  Status CheckData(const char* what, ConstMatrixView x, ConstMatrixView y,
                   const ConstMatrixView* w) const {
    const std::string m = std::string("MlpTrainer::") + what + ": ";
    if (x.rows != shape.input_size() || y.rows != shape.total_output_size() ||
        x.cols != y.cols || x.cols < 0) {
      return Status::InvalidArgument(
          m + "bank " + shape.ToString() + " needs x " + std::to_string(shape.input_size()) +
          " x B and y " + std::to_string(shape.total_output_size()) + " x B, got " +
          std::to_string(x.rows) + " x " + std::to_string(x.cols) + " and " +
          std::to_string(y.rows) + " x " + std::to_string(y.cols));
    }
    if (w != nullptr && (w->rows != y.rows || w->cols != y.cols)) {
      return Status::InvalidArgument(m + "weights are " + std::to_string(w->rows) + " x " +
                                     std::to_string(w->cols) + ", targets " +
                                     std::to_string(y.rows) + " x " + std::to_string(y.cols));
    }
    if (x.cols > 0 && (x.data == nullptr || y.data == nullptr ||
                       (w != nullptr && w->data == nullptr))) {
      return Status::InvalidArgument(m + "null data");
    }
    return Status::Ok();
  }

  Status Train(ConstMatrixView x, ConstMatrixView y, const ConstMatrixView* wt,
               std::vector<float>* losses) {
    MOCAPNET_RETURN_IF_ERROR(CheckData("TrainBatch", x, y, wt));
    const int E = shape.num_encoders, B = x.cols;
    if (B == 0) return Status::InvalidArgument("MlpTrainer::TrainBatch: empty batch");
    std::vector<float> local;
    std::vector<float>& out = losses ? *losses : local;
    out.assign(E, std::numeric_limits<float>::quiet_NaN());
    std::vector<int> list;
    for (int e = 0; e < E; ++e) {
      if (enc[e].active) list.push_back(e);
    }
    const int d_out = shape.output_size();
    const size_t ldt = static_cast<size_t>(shape.total_output_size());
    const double rate = opt.dropout_rate;
    const uint64_t threshold = static_cast<uint64_t>(std::ceil(rate * 4294967296.0));
    ForEach(list, [&](int tid, int e) {
      ThreadState& ts = threads[tid];
      EncoderState& es = enc[e];
      if (ts.gw.size() != static_cast<size_t>(L())) {
        ts.gw.resize(L());
        ts.gb.resize(L());
        for (int l = 0; l < L(); ++l) {
          ts.gw[l].resize(WSize(l));
          ts.gb[l].resize(BSize(l));
        }
        ts.keep.resize(shape.num_hidden_layers());
        ts.keep_ptrs.resize(shape.num_hidden_layers());
      }
      const uint8_t* const* keep = nullptr;
      if (rate > 0) {
        for (int l = 0; l < shape.num_hidden_layers(); ++l) {
          std::vector<uint8_t>& k = ts.keep[l];
          k.resize(static_cast<size_t>(shape.widths[l + 1]) * B);
          for (uint8_t& v : k) v = es.rng.Next() >= threshold ? 1 : 0;
          ts.keep_ptrs[l] = k.data();
        }
        keep = ts.keep_ptrs.data();
      }
      internal::EncoderNet<float>::Grads g;
      for (int l = 0; l < L(); ++l) {
        g.w.push_back(ts.gw[l].data());
        g.b.push_back(ts.gb[l].data());
      }
      const float* t = y.data + static_cast<size_t>(e) * d_out;
      const float* sw = wt ? wt->data + static_cast<size_t>(e) * d_out : nullptr;
      const double loss =
          ts.net.LossAndGradients(ParamsOf(es), x.data, B, t, ldt, sw, keep, rate, &g);
      out[e] = static_cast<float>(loss);
      if (ts.net.last_weight_sum() > 0) ApplyUpdate(&es, ts);
    });
    return Status::Ok();
  }

  Status Eval(ConstMatrixView x, ConstMatrixView y, const ConstMatrixView* wt,
              std::vector<float>* mse) {
    MOCAPNET_RETURN_IF_ERROR(CheckData("Evaluate", x, y, wt));
    if (mse == nullptr) return Status::InvalidArgument("MlpTrainer::Evaluate: null output");
    const int E = shape.num_encoders, N = x.cols, d_out = shape.output_size();
    const size_t ld = static_cast<size_t>(shape.total_output_size());
    mse->assign(E, 0.0f);
    std::vector<int> list(E);
    for (int e = 0; e < E; ++e) list[e] = e;
    std::vector<std::vector<float>> preds(threads.size());
    ForEach(list, [&](int tid, int e) {
      ThreadState& ts = threads[tid];
      std::vector<float>& pred = preds[tid];
      double sse = 0, wsum = 0;
      for (int c0 = 0; c0 < N; c0 += opt.eval_chunk) {
        const int nc = std::min(opt.eval_chunk, N - c0);
        pred.resize(static_cast<size_t>(d_out) * nc);
        ts.net.Predict(ParamsOf(enc[e]), x.data + static_cast<size_t>(c0) * x.rows, nc,
                       pred.data(), d_out);
        for (int j = 0; j < nc; ++j) {
          const size_t col = static_cast<size_t>(c0 + j) * ld + static_cast<size_t>(e) * d_out;
          for (int o = 0; o < d_out; ++o) {
            const double w = wt ? static_cast<double>(wt->data[col + o]) : 1.0;
            const double err = static_cast<double>(pred[j * d_out + o]) - y.data[col + o];
            sse += w * err * err;
            wsum += w;
          }
        }
      }
      (*mse)[e] = wsum > 0 ? static_cast<float>(sse / wsum) : 0.0f;
    });
    return Status::Ok();
  }

  // -------------------------------------------------------- checkpoints

  template <class Get>
  std::vector<float> Gather(int l, bool weight, Get get) const {
    const size_t n = weight ? WSize(l) : BSize(l);
    std::vector<float> out(n * shape.num_encoders, 0.0f);
    for (int e = 0; e < shape.num_encoders; ++e) {
      const AVec* v = get(enc[e], l, weight);
      if (v != nullptr) std::copy(v->begin(), v->end(), out.begin() + e * n);
    }
    return out;
  }
};

MlpTrainer::MlpTrainer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MlpTrainer::MlpTrainer(MlpTrainer&&) noexcept = default;
MlpTrainer& MlpTrainer::operator=(MlpTrainer&&) noexcept = default;
MlpTrainer::~MlpTrainer() = default;

Result<MlpTrainer> MlpTrainer::Create(const MlpBankShape& shape, const TrainerOptions& options) {
  MOCAPNET_RETURN_IF_ERROR(shape.Validate());
  MOCAPNET_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>(shape, options);
  impl->enc.resize(shape.num_encoders);
  for (int e = 0; e < shape.num_encoders; ++e) impl->InitEncoder(e, &impl->enc[e]);
  return MlpTrainer(std::move(impl));
}

const MlpBankShape& MlpTrainer::shape() const { return impl_->shape; }
const TrainerOptions& MlpTrainer::options() const { return impl_->opt; }

Status MlpTrainer::set_learning_rate(float learning_rate) {
  if (!(learning_rate > 0) || !std::isfinite(learning_rate)) {
    return Status::InvalidArgument("MlpTrainer::set_learning_rate: must be > 0");
  }
  impl_->opt.learning_rate = learning_rate;
  return Status::Ok();
}

Status MlpTrainer::TrainBatch(ConstMatrixView x, ConstMatrixView y, std::vector<float>* losses) {
  return impl_->Train(x, y, nullptr, losses);
}
Status MlpTrainer::TrainBatch(ConstMatrixView x, ConstMatrixView y, ConstMatrixView weights,
                              std::vector<float>* losses) {
  return impl_->Train(x, y, &weights, losses);
}
Status MlpTrainer::Evaluate(ConstMatrixView x, ConstMatrixView y, std::vector<float>* mse) {
  return impl_->Eval(x, y, nullptr, mse);
}
Status MlpTrainer::Evaluate(ConstMatrixView x, ConstMatrixView y, ConstMatrixView weights,
                            std::vector<float>* mse) {
  return impl_->Eval(x, y, &weights, mse);
}

Status MlpTrainer::Predict(ConstMatrixView x, MatrixView out) {
  Impl& m = *impl_;
  if (x.rows != m.shape.input_size() || out.rows != m.shape.total_output_size() ||
      x.cols != out.cols || x.cols < 0) {
    return Status::InvalidArgument("MlpTrainer::Predict: bank " + m.shape.ToString() +
                                   " maps " + std::to_string(m.shape.input_size()) + " x N to " +
                                   std::to_string(m.shape.total_output_size()) + " x N");
  }
  const int N = x.cols;
  if (N == 0) return Status::Ok();
  if (x.data == nullptr || out.data == nullptr) {
    return Status::InvalidArgument("MlpTrainer::Predict: null data");
  }
  const int d_out = m.shape.output_size();
  const size_t ld = static_cast<size_t>(m.shape.total_output_size());
  std::vector<int> list(m.shape.num_encoders);
  for (int e = 0; e < m.shape.num_encoders; ++e) list[e] = e;
  m.ForEach(list, [&](int tid, int e) {
    for (int c0 = 0; c0 < N; c0 += m.opt.eval_chunk) {
      const int nc = std::min(m.opt.eval_chunk, N - c0);
      m.threads[tid].net.Predict(m.ParamsOf(m.enc[e]), x.data + static_cast<size_t>(c0) * x.rows,
                                 nc, out.data + c0 * ld + static_cast<size_t>(e) * d_out, ld);
    }
  });
  return Status::Ok();
}

Status MlpTrainer::SetActive(int encoder, bool active) {
  MOCAPNET_RETURN_IF_ERROR(impl_->CheckEncoder(encoder, "SetActive"));
  impl_->enc[encoder].active = active;
  return Status::Ok();
}
bool MlpTrainer::active(int encoder) const {
  return impl_->CheckEncoder(encoder, "active").ok() && impl_->enc[encoder].active;
}
int64_t MlpTrainer::step(int encoder) const {
  return impl_->CheckEncoder(encoder, "step").ok() ? impl_->enc[encoder].step : -1;
}
bool MlpTrainer::has_best(int encoder) const {
  return impl_->CheckEncoder(encoder, "has_best").ok() && impl_->enc[encoder].has_best;
}

Status MlpTrainer::SnapshotBest(int encoder) {
  MOCAPNET_RETURN_IF_ERROR(impl_->CheckEncoder(encoder, "SnapshotBest"));
  EncoderState& e = impl_->enc[encoder];
  e.best_w = e.w;
  e.best_b = e.b;
  e.has_best = true;
  return Status::Ok();
}

Status MlpTrainer::RestoreBest(int encoder) {
  MOCAPNET_RETURN_IF_ERROR(impl_->CheckEncoder(encoder, "RestoreBest"));
  EncoderState& e = impl_->enc[encoder];
  if (!e.has_best) {
    return Status::InvalidArgument("MlpTrainer::RestoreBest: encoder " + std::to_string(encoder) +
                                   " has no best snapshot");
  }
  for (int l = 0; l < impl_->L(); ++l) {
    std::copy(e.best_w[l].begin(), e.best_w[l].end(), e.w[l].begin());
    std::copy(e.best_b[l].begin(), e.best_b[l].end(), e.b[l].begin());
  }
  return Status::Ok();
}

Status MlpTrainer::CopyEncoder(int src, int dst, bool copy_optimizer_state) {
  MOCAPNET_RETURN_IF_ERROR(impl_->CheckEncoder(src, "CopyEncoder"));
  MOCAPNET_RETURN_IF_ERROR(impl_->CheckEncoder(dst, "CopyEncoder"));
  if (src == dst) return Status::Ok();
  const EncoderState& s = impl_->enc[src];
  EncoderState& d = impl_->enc[dst];
  d.w = s.w;
  d.b = s.b;
  if (copy_optimizer_state) {
    d.m1_w = s.m1_w;
    d.m1_b = s.m1_b;
    d.m2_w = s.m2_w;
    d.m2_b = s.m2_b;
    d.step = s.step;
  } else {
    impl_->ResetOptimizer(&d);
  }
  d.best_w.clear();
  d.best_b.clear();
  d.has_best = false;
  return Status::Ok();
}

namespace {
// Copies encoder `src` of `from` into `d` (training form), dividing layers
// 1..K by `unscale` (1 = copy exactly).
void CopyEncoderWeights(const MlpBankParameters& from, int src, float unscale, int layers,
                        EncoderState* d) {
  for (int l = 0; l < layers; ++l) {
    const size_t nw = static_cast<size_t>(from.shape.widths[l]) * from.shape.widths[l + 1];
    const size_t nb = static_cast<size_t>(from.shape.widths[l + 1]);
    const float* w = from.weights[l].data() + static_cast<size_t>(src) * nw;
    if (l >= 1 && unscale != 1.0f) {
      for (size_t i = 0; i < nw; ++i) d->w[l][i] = w[i] / unscale;
    } else {
      std::copy_n(w, nw, d->w[l].begin());
    }
    std::copy_n(from.biases[l].begin() + static_cast<size_t>(src) * nb, nb, d->b[l].begin());
  }
}
}  // namespace

Status MlpTrainer::SetEncoderParameters(int dst, const MlpBankParameters& from, int src) {
  MOCAPNET_RETURN_IF_ERROR(impl_->CheckEncoder(dst, "SetEncoderParameters"));
  if (from.shape.widths != impl_->shape.widths) {
    return Status::InvalidArgument("MlpTrainer::SetEncoderParameters: widths of " +
                                   from.shape.ToString() + " differ from " +
                                   impl_->shape.ToString());
  }
  MOCAPNET_RETURN_IF_ERROR(from.Validate());
  if (src < 0 || src >= from.shape.num_encoders) {
    return Status::InvalidArgument("MlpTrainer::SetEncoderParameters: source encoder " +
                                   std::to_string(src) + " outside [0, " +
                                   std::to_string(from.shape.num_encoders) + ")");
  }
  EncoderState& d = impl_->enc[dst];
  CopyEncoderWeights(from, src, static_cast<float>(impl_->EvalScale()), impl_->L(), &d);
  impl_->ResetOptimizer(&d);
  d.best_w.clear();
  d.best_b.clear();
  d.has_best = false;
  return Status::Ok();
}

MlpBankParameters MlpTrainer::training_parameters() const {
  const Impl& m = *impl_;
  MlpBankParameters p;
  p.shape = m.shape;
  for (int l = 0; l < m.L(); ++l) {
    p.weights.push_back(m.Gather(l, true, [](const EncoderState& e, int ll, bool) { return &e.w[ll]; }));
    p.biases.push_back(m.Gather(l, false, [](const EncoderState& e, int ll, bool) { return &e.b[ll]; }));
  }
  return p;
}

MlpBankParameters MlpTrainer::parameters() const {
  MlpBankParameters p = training_parameters();
  const float s = static_cast<float>(impl_->EvalScale());
  if (s != 1.0f) {
    // W_l (s h) == (s W_l) h: fold the evaluation dropout scale of hidden
    // layer l-1 into the weights of layer l.
    for (int l = 1; l < p.shape.num_layers(); ++l) {
      for (float& w : p.weights[l]) w *= s;
    }
  }
  return p;
}

double MlpTrainer::eval_dropout_scale() const { return impl_->EvalScale(); }

Status MlpTrainer::SetParameters(const MlpBankParameters& params) {
  if (!(params.shape == impl_->shape)) {
    return Status::InvalidArgument("MlpTrainer::SetParameters: shape " + params.shape.ToString() +
                                   " differs from " + impl_->shape.ToString());
  }
  MOCAPNET_RETURN_IF_ERROR(params.Validate());
  for (int e = 0; e < impl_->shape.num_encoders; ++e) {
    MOCAPNET_RETURN_IF_ERROR(SetEncoderParameters(e, params, e));
  }
  return Status::Ok();
}

Status MlpTrainer::SetTrainingParameters(const MlpBankParameters& params) {
  if (!(params.shape == impl_->shape)) {
    return Status::InvalidArgument("MlpTrainer::SetTrainingParameters: shape " +
                                   params.shape.ToString() + " differs from " +
                                   impl_->shape.ToString());
  }
  MOCAPNET_RETURN_IF_ERROR(params.Validate());
  for (int e = 0; e < impl_->shape.num_encoders; ++e) {
    EncoderState& d = impl_->enc[e];
    CopyEncoderWeights(params, e, 1.0f, impl_->L(), &d);
    impl_->ResetOptimizer(&d);
    d.best_w.clear();
    d.best_b.clear();
    d.has_best = false;
  }
  return Status::Ok();
}

Result<MlpBank> MlpTrainer::ExportBank() const { return MlpBank::Create(parameters()); }

// ------------------------------------------------------------ checkpoints

namespace {
constexpr int32_t kStateVersion = 1;
}

Status MlpTrainer::SaveState(const std::string& path) const {
  const Impl& m = *impl_;
  const int E = m.shape.num_encoders;
  TensorFileWriter w;
  const int32_t version = kStateVersion, num = E;
  const int32_t optimizer = static_cast<int32_t>(m.opt.optimizer);
  std::vector<int32_t> widths(m.shape.widths.begin(), m.shape.widths.end());
  MOCAPNET_RETURN_IF_ERROR(w.AddInt32("trainer.version", {1}, {&version, 1}));
  MOCAPNET_RETURN_IF_ERROR(w.AddInt32("trainer.num_encoders", {1}, {&num, 1}));
  MOCAPNET_RETURN_IF_ERROR(
      w.AddInt32("trainer.widths", {static_cast<int64_t>(widths.size())}, widths));
  MOCAPNET_RETURN_IF_ERROR(w.AddInt32("trainer.optimizer", {1}, {&optimizer, 1}));
  std::vector<int64_t> steps(E), rng(2 * E);
  std::vector<int32_t> active(E), has_best(E);
  for (int e = 0; e < E; ++e) {
    steps[e] = m.enc[e].step;
    rng[2 * e] = std::bit_cast<int64_t>(m.enc[e].rng.state);
    rng[2 * e + 1] = std::bit_cast<int64_t>(m.enc[e].rng.inc);
    active[e] = m.enc[e].active;
    has_best[e] = m.enc[e].has_best;
  }
  MOCAPNET_RETURN_IF_ERROR(w.AddInt64("trainer.step", {E}, steps));
  MOCAPNET_RETURN_IF_ERROR(w.AddInt64("trainer.rng", {E, 2}, rng));
  MOCAPNET_RETURN_IF_ERROR(w.AddInt32("trainer.active", {E}, active));
  MOCAPNET_RETURN_IF_ERROR(w.AddInt32("trainer.has_best", {E}, has_best));
  using Getter = const AVec* (*)(const EncoderState&, int, bool);
  struct Kind {
    const char* name;
    Getter get;
  };
  std::vector<Kind> kinds = {
      {"param", [](const EncoderState& e, int l, bool wt) { return wt ? &e.w[l] : &e.b[l]; }},
      {"moment2", [](const EncoderState& e, int l, bool wt) { return wt ? &e.m2_w[l] : &e.m2_b[l]; }},
      {"best", [](const EncoderState& e, int l, bool wt) -> const AVec* {
         if (!e.has_best) return nullptr;
         return wt ? &e.best_w[l] : &e.best_b[l];
       }}};
  if (m.opt.optimizer == Optimizer::kAdam) {
    kinds.push_back(
        {"moment1", [](const EncoderState& e, int l, bool wt) { return wt ? &e.m1_w[l] : &e.m1_b[l]; }});
  }
  for (const Kind& k : kinds) {
    for (int l = 0; l < m.L(); ++l) {
      const int64_t in = m.shape.widths[l], out = m.shape.widths[l + 1];
      MOCAPNET_RETURN_IF_ERROR(
          w.AddFloat32(LayerName(k.name, l, "weight"), {E, out, in}, m.Gather(l, true, k.get)));
      MOCAPNET_RETURN_IF_ERROR(
          w.AddFloat32(LayerName(k.name, l, "bias"), {E, out}, m.Gather(l, false, k.get)));
    }
  }
  return w.WriteFile(path);
}

Status MlpTrainer::LoadState(const std::string& path) {
  Impl& m = *impl_;
  Result<TensorFile> file = TensorFile::ReadFile(path);
  if (!file.ok()) return file.status();
  const TensorFile& f = *file;
  const std::string ctx = f.Context();
  const int E = m.shape.num_encoders;
  auto i32 = [&](const char* name, std::initializer_list<int64_t> dims) { return f.Int32(name, dims); };
  Result<std::span<const int32_t>> version = i32("trainer.version", {1});
  if (!version.ok()) return version.status();
  if ((*version)[0] != kStateVersion) {
    return Status::Corrupt(ctx + ": unsupported trainer state version " +
                           std::to_string((*version)[0]));
  }
  Result<std::span<const int32_t>> num = i32("trainer.num_encoders", {1});
  if (!num.ok()) return num.status();
  Result<std::span<const int32_t>> widths = f.Int32("trainer.widths");
  if (!widths.ok()) return widths.status();
  MlpBankShape stored;
  stored.num_encoders = (*num)[0];
  stored.widths.assign(widths->begin(), widths->end());
  if (!(stored == m.shape)) {
    return Status::InvalidArgument(ctx + ": trainer state is for shape " + stored.ToString() +
                                   ", this trainer has " + m.shape.ToString());
  }
  Result<std::span<const int32_t>> optimizer = i32("trainer.optimizer", {1});
  if (!optimizer.ok()) return optimizer.status();
  if ((*optimizer)[0] != static_cast<int32_t>(m.opt.optimizer)) {
    return Status::InvalidArgument(ctx + ": trainer state was written with optimizer " +
                                   std::to_string((*optimizer)[0]) + ", this trainer uses " +
                                   std::to_string(static_cast<int32_t>(m.opt.optimizer)));
  }
  Result<std::span<const int64_t>> steps = f.Int64("trainer.step", {E});
  if (!steps.ok()) return steps.status();
  Result<std::span<const int64_t>> rng = f.Int64("trainer.rng", {E, 2});
  if (!rng.ok()) return rng.status();
  Result<std::span<const int32_t>> active = i32("trainer.active", {E});
  if (!active.ok()) return active.status();
  Result<std::span<const int32_t>> has_best = i32("trainer.has_best", {E});
  if (!has_best.ok()) return has_best.status();

  std::vector<EncoderState> next(E);
  for (int e = 0; e < E; ++e) {
    next[e].step = (*steps)[e];
    next[e].rng.state = std::bit_cast<uint64_t>((*rng)[2 * e]);
    next[e].rng.inc = std::bit_cast<uint64_t>((*rng)[2 * e + 1]);
    next[e].active = (*active)[e] != 0;
    next[e].has_best = (*has_best)[e] != 0;
    if (next[e].step < 0 || (next[e].rng.inc & 1) == 0) {
      return Status::Corrupt(ctx + ": encoder " + std::to_string(e) +
                             " has an invalid step count or random stream");
    }
  }
  using Setter = std::vector<AVec>& (*)(EncoderState&, bool);
  struct Kind {
    const char* name;
    Setter set;
    bool wanted;
  };
  const bool adam = m.opt.optimizer == Optimizer::kAdam;
  const Kind kinds[] = {
      {"param", [](EncoderState& e, bool wt) -> std::vector<AVec>& { return wt ? e.w : e.b; }, true},
      {"moment2", [](EncoderState& e, bool wt) -> std::vector<AVec>& { return wt ? e.m2_w : e.m2_b; }, true},
      {"moment1", [](EncoderState& e, bool wt) -> std::vector<AVec>& { return wt ? e.m1_w : e.m1_b; }, adam},
      {"best", [](EncoderState& e, bool wt) -> std::vector<AVec>& { return wt ? e.best_w : e.best_b; }, true},
  };
  for (const Kind& k : kinds) {
    if (!k.wanted) continue;
    for (int l = 0; l < m.L(); ++l) {
      const int64_t in = m.shape.widths[l], out = m.shape.widths[l + 1];
      for (bool wt : {true, false}) {
        const std::string name = LayerName(k.name, l, wt ? "weight" : "bias");
        Result<std::span<const float>> t =
            wt ? f.Float32(name, {E, out, in}) : f.Float32(name, {E, out});
        if (!t.ok()) return t.status();
        const size_t n = wt ? m.WSize(l) : m.BSize(l);
        for (size_t i = 0; i < t->size(); ++i) {
          if (!std::isfinite((*t)[i])) {
            return Status::Corrupt(ctx + ": tensor '" + name + "': element " + std::to_string(i) +
                                   " (encoder " + std::to_string(i / n) + ") is not finite");
          }
        }
        for (int e = 0; e < E; ++e) {
          if (std::string(k.name) == "best" && !next[e].has_best) continue;
          std::vector<AVec>& dst = k.set(next[e], wt);
          dst.resize(m.L());
          dst[l].assign(t->begin() + e * n, t->begin() + (e + 1) * n);
        }
      }
    }
  }
  m.enc = std::move(next);
  return Status::Ok();
}

// ========================================================= EarlyStopping

EarlyStopping::EarlyStopping(int num_encoders, Options options)
    : options_(options),
      best_(std::max(num_encoders, 0), std::numeric_limits<double>::infinity()),
      reference_(std::max(num_encoders, 0), std::numeric_limits<double>::infinity()),
      best_epoch_(std::max(num_encoders, 0), -1),
      wait_(std::max(num_encoders, 0), 0),
      improved_(std::max(num_encoders, 0), 0),
      stopped_(std::max(num_encoders, 0), 0) {}

Status EarlyStopping::Update(std::span<const float> losses) {
  if (losses.size() != best_.size()) {
    return Status::InvalidArgument("EarlyStopping::Update: " + std::to_string(losses.size()) +
                                   " losses for " + std::to_string(best_.size()) + " encoders");
  }
  for (size_t e = 0; e < best_.size(); ++e) {
    improved_[e] = 0;
    if (stopped_[e]) continue;
    const double loss = losses[e];
    if (loss < best_[e]) {  // false for NaN
      best_[e] = loss;
      best_epoch_[e] = epochs_;
      improved_[e] = 1;
    }
    const double bar = std::isinf(reference_[e])
                           ? reference_[e]
                           : (options_.relative ? reference_[e] * (1.0 - options_.min_delta)
                                                : reference_[e] - options_.min_delta);
    if (loss < bar) {
      reference_[e] = loss;
      wait_[e] = 0;
    } else if (++wait_[e] >= options_.patience) {
      stopped_[e] = 1;
    }
  }
  ++epochs_;
  return Status::Ok();
}

bool EarlyStopping::all_stopped() const {
  return std::all_of(stopped_.begin(), stopped_.end(), [](uint8_t s) { return s != 0; });
}

Status EarlyStopping::AppendTo(TensorFileWriter* writer, std::string_view prefix) const {
  if (writer == nullptr) return Status::InvalidArgument("EarlyStopping::AppendTo: null writer");
  const std::string p = std::string(prefix) + "early_stopping.";
  const int64_t E = num_encoders();
  const std::vector<int64_t> config = {std::bit_cast<int64_t>(options_.min_delta),
                                       options_.patience, options_.relative ? 1 : 0, epochs_};
  std::vector<int64_t> best(E), ref(E);
  std::vector<int32_t> improved(E), stopped(E);
  for (int64_t e = 0; e < E; ++e) {
    best[e] = std::bit_cast<int64_t>(best_[e]);
    ref[e] = std::bit_cast<int64_t>(reference_[e]);
    improved[e] = improved_[e];
    stopped[e] = stopped_[e];
  }
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt64(p + "config", {4}, config));
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt64(p + "best_bits", {E}, best));
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt64(p + "reference_bits", {E}, ref));
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt32(p + "best_epoch", {E}, best_epoch_));
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt32(p + "wait", {E}, wait_));
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt32(p + "improved", {E}, improved));
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt32(p + "stopped", {E}, stopped));
  return Status::Ok();
}

Result<EarlyStopping> EarlyStopping::FromTensorFile(const TensorFile& file,
                                                    std::string_view prefix) {
  const std::string p = std::string(prefix) + "early_stopping.";
  Result<std::span<const int64_t>> config = file.Int64(p + "config", {4});
  if (!config.ok()) return config.status();
  Result<std::span<const int64_t>> best = file.Int64(p + "best_bits");
  if (!best.ok()) return best.status();
  const int64_t E = static_cast<int64_t>(best->size());
  Options o;
  o.min_delta = std::bit_cast<double>((*config)[0]);
  o.patience = static_cast<int>((*config)[1]);
  o.relative = (*config)[2] != 0;
  EarlyStopping es(static_cast<int>(E), o);
  es.epochs_ = static_cast<int>((*config)[3]);
  Result<std::span<const int64_t>> ref = file.Int64(p + "reference_bits", {E});
  if (!ref.ok()) return ref.status();
  Result<std::span<const int32_t>> best_epoch = file.Int32(p + "best_epoch", {E});
  if (!best_epoch.ok()) return best_epoch.status();
  Result<std::span<const int32_t>> wait = file.Int32(p + "wait", {E});
  if (!wait.ok()) return wait.status();
  Result<std::span<const int32_t>> improved = file.Int32(p + "improved", {E});
  if (!improved.ok()) return improved.status();
  Result<std::span<const int32_t>> stopped = file.Int32(p + "stopped", {E});
  if (!stopped.ok()) return stopped.status();
  for (int64_t e = 0; e < E; ++e) {
    es.best_[e] = std::bit_cast<double>((*best)[e]);
    es.reference_[e] = std::bit_cast<double>((*ref)[e]);
    es.best_epoch_[e] = (*best_epoch)[e];
    es.wait_[e] = (*wait)[e];
    es.improved_[e] = (*improved)[e] != 0;
    es.stopped_[e] = (*stopped)[e] != 0;
  }
  return es;
}

}  // namespace mocapnet::offline
