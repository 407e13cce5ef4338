#include "mocapnet/offline/mlp_trainer.h"

#include <atomic>
#include <cmath>
#include <limits>
#include <utility>

#include "mlp_trainer_state.h"

namespace mocapnet::offline {

namespace {

// Standard deviation of N(0,1) truncated to [-2, 2].
constexpr double kTruncatedStddev = 0.87962566103423978;

}  // namespace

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

void MlpTrainer::Impl::InitEncoder(int index, EncoderState* e) const {
  // Each encoder its own stream, so the result does not depend on which thread trains it.
  e->rng = Random::FromSeed(opt.seed ^ (0xD1B54A32D192ED03ull * (static_cast<uint64_t>(index) + 1)));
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
void MlpTrainer::Impl::ForEach(const std::vector<int>& list, const std::function<void(int, int)>& fn) {
  std::atomic<size_t> next{0};
  pool.Run([&](int tid) {
    for (;;) {
      const size_t i = next.fetch_add(1);
      if (i >= list.size()) return;
      fn(tid, list[i]);
    }
  });
}

void MlpTrainer::Impl::ApplyUpdate(EncoderState* e, const ThreadState& ts) const {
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

Status MlpTrainer::Impl::CheckData(const char* what, ConstMatrixView x, ConstMatrixView y,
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

Status MlpTrainer::Impl::Train(ConstMatrixView x, ConstMatrixView y, const ConstMatrixView* wt,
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

Status MlpTrainer::Impl::Eval(ConstMatrixView x, ConstMatrixView y, const ConstMatrixView* wt,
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

}  // namespace mocapnet::offline
