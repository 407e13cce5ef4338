// The state of an MlpTrainer (mlp_trainer.h), shared by its two source
// files: mlp_trainer.cpp (creation, training, evaluation, weights) and
// mlp_trainer_checkpoint.cpp (SaveState, LoadState). Private to them.
//
// Per encoder: its parameters (bank layout per layer), optimizer moments,
// best snapshot, step count and random stream (offline/random.h); per
// worker thread: an EncoderNet and its gradient and mask scratch.
//
// Thread safety: as MlpTrainer; during a ThreadPool::Run each encoder is
// touched by one thread only, each ThreadState by its own thread only.
#pragma once

// GCC 12 reports its own AVX-512 intrinsic headers (reached through Eigen)
// as using an uninitialised pass-through operand (GCC PR 105593). Harmless.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "mocapnet/offline/encoder_net.h"
#include "mocapnet/offline/mlp_trainer.h"
#include "mocapnet/offline/random.h"
#include "mocapnet/offline/thread_pool.h"

namespace mocapnet::offline {

using AVec = std::vector<float, Eigen::aligned_allocator<float>>;

struct EncoderState {
  std::vector<AVec> w, b;          // parameters, bank layout per layer
  std::vector<AVec> m1_w, m1_b;    // Adam m (unused by RMSprop)
  std::vector<AVec> m2_w, m2_b;    // RMSprop ms / Adam v
  std::vector<AVec> best_w, best_b;
  bool has_best = false;
  bool active = true;
  int64_t step = 0;
  Random rng;  // initial weights, then dropout masks
};

struct ThreadState {
  explicit ThreadState(const std::vector<int>& widths) : net(widths) {}
  internal::EncoderNet<float> net;
  std::vector<AVec> gw, gb;
  std::vector<std::vector<uint8_t>> keep;
  std::vector<const uint8_t*> keep_ptrs;
};

inline void ZeroLike(const std::vector<AVec>& src, std::vector<AVec>* dst) {
  dst->resize(src.size());
  for (size_t i = 0; i < src.size(); ++i) (*dst)[i].assign(src[i].size(), 0.0f);
}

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

  void InitEncoder(int index, EncoderState* e) const;

  // Runs fn(thread, encoder) for every encoder in `list`, dynamically
  // scheduled; each encoder is handled entirely by one thread.
  void ForEach(const std::vector<int>& list, const std::function<void(int, int)>& fn);

  void ApplyUpdate(EncoderState* e, const ThreadState& ts) const;

  Status CheckEncoder(int e, const char* what) const {
    if (e < 0 || e >= shape.num_encoders) {
      return Status::InvalidArgument(std::string("MlpTrainer::") + what + ": encoder " +
                                     std::to_string(e) + " outside [0, " +
                                     std::to_string(shape.num_encoders) + ")");
    }
    return Status::Ok();
  }

  Status CheckData(const char* what, ConstMatrixView x, ConstMatrixView y,
                   const ConstMatrixView* w) const;

  Status Train(ConstMatrixView x, ConstMatrixView y, const ConstMatrixView* wt,
               std::vector<float>* losses);

  Status Eval(ConstMatrixView x, ConstMatrixView y, const ConstMatrixView* wt,
              std::vector<float>* mse);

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

}  // namespace mocapnet::offline
