// MlpTrainer::SaveState and LoadState (mlp_trainer.h, CHECKPOINTS).
#include <bit>
#include <cmath>
#include <span>
#include <string>

#include "mlp_trainer_state.h"

namespace mocapnet::offline {

namespace {

constexpr int32_t kStateVersion = 1;


std::string LayerName(const char* kind, int l, const char* what) {
  return std::string(kind) + ".layer" + std::to_string(l) + "." + what;
}

}  // namespace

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
    rng[2 * e] = std::bit_cast<int64_t>(m.enc[e].rng.state());
    rng[2 * e + 1] = std::bit_cast<int64_t>(m.enc[e].rng.increment());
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
    next[e].rng = Random::FromState(std::bit_cast<uint64_t>((*rng)[2 * e]), std::bit_cast<uint64_t>((*rng)[2 * e + 1]));
    next[e].active = (*active)[e] != 0;
    next[e].has_best = (*has_best)[e] != 0;
    if (next[e].step < 0 || (next[e].rng.increment() & 1) == 0) {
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

}  // namespace mocapnet::offline
