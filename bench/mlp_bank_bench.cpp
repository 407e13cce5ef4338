// Benchmarks for the MocapNET encoder bank (MlpBank) and its trainer.
//
// Banks are shaped like the real angle ensembles: D_in = 749 (578 NSDM +
// 171 raw), E = 51 encoders, 3 hidden layers of width h(lambda) =
// round(749 / (3.4 lambda)), D_out = 2 (sin, cos).
//
// Counters:
//   FLOP/frame   nominal FLOPs per frame (2 x multiply-adds, MlpBankShape)
//   GFLOP/s      achieved rate (nominal FLOPs / wall time)
//   time/frame   time per frame (seconds, SI-prefixed)
//   weightGB/s   weight bytes read per call / time (memory-bound limit at 1 frame)
//   items/s      frames (or training samples) per second
// BM_EigenGemm gives the plain Eigen float GEMM rate on this machine in the
// same run; GFLOP/s of a bank divided by it is the "fraction of GEMM peak".
// BM_FmaPeak is the core's register-only FMA throughput (the hard ceiling).
// Rates use CPU time (Google Benchmark's default), so they stay meaningful
// on a shared machine; the Time column is wall time.
// BM_EigenBankForward is the same bank computed with Eigen::Map + noalias()
// GEMMs (stacked first layer, per-encoder later layers), for comparison.
//
//   mlp_bank_bench --benchmark_min_time=0.2
#include <benchmark/benchmark.h>

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Core>

#if defined(__AVX512F__) || (defined(__AVX2__) && defined(__FMA__))
#include <immintrin.h>
#endif

#include <cmath>
#include <map>
#include <memory>
#include <random>
#include <vector>

#include "mocapnet/mlp_bank.h"
#include "mocapnet/offline/mlp_trainer.h"

namespace mocapnet {
namespace {

constexpr int kInput = 749;
constexpr int kEncoders = 51;
constexpr int kOutput = 2;
const double kLambdas[] = {1.0, 1.5, 2.0, 3.0};

int HiddenWidth(double lambda) { return static_cast<int>(std::lround(kInput / (3.4 * lambda))); }

MlpBankShape AngleBankShape(double lambda) {
  const int h = HiddenWidth(lambda);
  MlpBankShape s;
  s.num_encoders = kEncoders;
  s.widths = {kInput, h, h, h, kOutput};
  return s;
}

MlpBankParameters RandomParameters(const MlpBankShape& shape) {
  MlpBankParameters p = MlpBankParameters::Zeros(shape);
  std::mt19937 rng(1);
  for (int l = 0; l < shape.num_layers(); ++l) {
    const float r = std::sqrt(3.0f / shape.widths[l]);
    std::uniform_real_distribution<float> u(-r, r);
    for (float& w : p.weights[l]) w = u(rng);
    for (float& b : p.biases[l]) b = 0.1f * u(rng);
  }
  return p;
}

struct BankFixture {
  MlpBankParameters params;
  std::unique_ptr<MlpBank> bank;
};

const BankFixture& Bank(int lambda_index) {
  static std::map<int, BankFixture> cache;
  auto it = cache.find(lambda_index);
  if (it == cache.end()) {
    BankFixture f;
    f.params = RandomParameters(AngleBankShape(kLambdas[lambda_index]));
    f.bank = std::make_unique<MlpBank>(std::move(MlpBank::Create(f.params).value()));
    it = cache.emplace(lambda_index, std::move(f)).first;
  }
  return it->second;
}

std::vector<float> RandomInput(int rows, int cols) {
  std::mt19937 rng(2);
  std::normal_distribution<float> n(0.0f, 1.0f);
  std::vector<float> x(static_cast<size_t>(rows) * cols);
  for (float& v : x) v = n(rng);
  return x;
}

void SetBankCounters(benchmark::State& state, const MlpBankShape& shape, int frames) {
  const double flops = static_cast<double>(shape.FlopsPerFrame());
  state.SetItemsProcessed(state.iterations() * frames);
  state.counters["FLOP/frame"] = flops;
  state.counters["GFLOP/s"] =
      benchmark::Counter(flops * frames * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["time/frame"] = benchmark::Counter(
      frames, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  // Weight bytes read per call / time: the memory-bound limit at frames = 1.
  state.counters["weightGB/s"] = benchmark::Counter(
      shape.ParameterCount() * 4e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["lambda"] = kLambdas[state.range(0)];
  state.counters["h"] = shape.widths[1];
}

// Args: lambda index, frames per call. frames == 1 uses ForwardFrame.
void BM_BankForward(benchmark::State& state) {
  const BankFixture& f = Bank(static_cast<int>(state.range(0)));
  const MlpBank& bank = *f.bank;
  const int n = static_cast<int>(state.range(1));
  const MlpBankShape& s = bank.shape();
  const std::vector<float> x = RandomInput(s.input_size(), n);
  std::vector<float> y(static_cast<size_t>(s.total_output_size()) * n);
  MlpBank::Workspace ws;
  ws.Reserve(bank, n);
  for (auto _ : state) {
    const Status done = n == 1 ? bank.ForwardFrame(x, y, &ws)
                               : bank.Forward({x.data(), s.input_size(), n}, {y.data(), s.total_output_size(), n}, &ws);
    if (!done.ok()) return state.SkipWithError(done.ToString().c_str());
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  SetBankCounters(state, s, n);
}

// The same computation with Eigen GEMMs (Map + noalias, preallocated).
void BM_EigenBankForward(benchmark::State& state) {
  using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const BankFixture& f = Bank(static_cast<int>(state.range(0)));
  const MlpBankShape& s = f.params.shape;
  const int n = static_cast<int>(state.range(1));
  const int E = s.num_encoders, h = s.widths[1], L = s.num_layers();
  const std::vector<float> xv = RandomInput(s.input_size(), n);
  Eigen::Map<const Eigen::MatrixXf> X(xv.data(), s.input_size(), n);
  Eigen::Map<const RowMat> W0(f.params.weights[0].data(), E * h, s.input_size());
  Eigen::Map<const Eigen::VectorXf> b0(f.params.biases[0].data(), E * h);
  Eigen::MatrixXf Z0(E * h, n), A(h, n), B(h, n), Y(E * kOutput, n);
  for (auto _ : state) {
    Z0.noalias() = W0 * X;
    Z0.colwise() += b0;
    SeluInPlace(Z0.data(), static_cast<size_t>(Z0.size()));
    for (int e = 0; e < E; ++e) {
      const Eigen::MatrixXf* in = nullptr;
      Eigen::MatrixXf* bufs[2] = {&A, &B};
      for (int l = 1; l < L; ++l) {
        const int i = s.widths[l], o = s.widths[l + 1];
        Eigen::Map<const RowMat> W(f.params.weights[l].data() + static_cast<size_t>(e) * o * i, o, i);
        Eigen::Map<const Eigen::VectorXf> b(f.params.biases[l].data() + static_cast<size_t>(e) * o, o);
        if (l == L - 1) {
          auto out = Y.middleRows(e * kOutput, kOutput);
          out.noalias() = W * *in;
          out.colwise() += b;
        } else {
          Eigen::MatrixXf& dst = *bufs[l % 2];
          if (l == 1) {
            dst.noalias() = W * Z0.middleRows(e * h, h);
          } else {
            dst.noalias() = W * *in;
          }
          dst.colwise() += b;
          SeluInPlace(dst.data(), static_cast<size_t>(dst.size()));
          in = &dst;
        }
      }
    }
    benchmark::DoNotOptimize(Y.data());
    benchmark::ClobberMemory();
  }
  SetBankCounters(state, s, n);
}

void BankArgs(benchmark::internal::Benchmark* b) {
  for (int l = 0; l < 4; ++l) {
    for (int n : {1, 8, 64, 256}) b->Args({l, n});
  }
  b->ArgNames({"lambda_idx", "frames"});
  b->Unit(benchmark::kMicrosecond);
}

BENCHMARK(BM_BankForward)->Apply(BankArgs);
BENCHMARK(BM_EigenBankForward)->Apply(BankArgs);

// Plain Eigen float GEMM, the machine's practical single-thread peak.
void BM_EigenGemm(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(n, n), b = Eigen::MatrixXf::Random(n, n), c(n, n);
  for (auto _ : state) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * n * n * n * 1e-9,
                                                 benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_EigenGemm)->Arg(512)->Unit(benchmark::kMicrosecond);

// 12 independent FMA chains in registers: peak float FMA throughput.
void BM_FmaPeak(benchmark::State& state) {
#if defined(__AVX512F__)
  using V = __m512;
  constexpr int kLanes = 16;
#define MN_FMA(a) a = _mm512_fmadd_ps(a, b, c)
  const V b = _mm512_set1_ps(0.9999999f), c = _mm512_set1_ps(1e-7f);
#elif defined(__AVX2__) && defined(__FMA__)
  using V = __m256;
  constexpr int kLanes = 8;
#define MN_FMA(a) a = _mm256_fmadd_ps(a, b, c)
  const V b = _mm256_set1_ps(0.9999999f), c = _mm256_set1_ps(1e-7f);
#endif
#if defined(MN_FMA)
  V a0 = b, a1 = b, a2 = b, a3 = b, a4 = b, a5 = b, a6 = b, a7 = b, a8 = b, a9 = b, a10 = b, a11 = b;
  constexpr int kInner = 1000;
  for (auto _ : state) {
    for (int i = 0; i < kInner; ++i) {
      MN_FMA(a0); MN_FMA(a1); MN_FMA(a2); MN_FMA(a3); MN_FMA(a4); MN_FMA(a5);
      MN_FMA(a6); MN_FMA(a7); MN_FMA(a8); MN_FMA(a9); MN_FMA(a10); MN_FMA(a11);
      __asm__ volatile("" : "+v"(a0), "+v"(a1), "+v"(a2), "+v"(a3), "+v"(a4), "+v"(a5));
      __asm__ volatile("" : "+v"(a6), "+v"(a7), "+v"(a8), "+v"(a9), "+v"(a10), "+v"(a11));
    }
  }
  benchmark::DoNotOptimize(a0);
  state.counters["GFLOP/s"] = benchmark::Counter(12.0 * kInner * kLanes * 2 * 1e-9,
                                                 benchmark::Counter::kIsIterationInvariantRate);
#undef MN_FMA
#else
  for (auto _ : state) {
  }
  state.SkipWithError("no AVX2/AVX-512 FMA in this build");
#endif
}
BENCHMARK(BM_FmaPeak);

// Training throughput: one TrainBatch on a full bank (RMSprop, dropout 0.2).
// Args: lambda index, threads, batch size (256; 20 is the paper's batch,
// where the per-step optimizer update over all weights costs about as much
// as the arithmetic).
void BM_TrainBatch(benchmark::State& state) {
  const MlpBankShape shape = AngleBankShape(kLambdas[state.range(0)]);
  offline::TrainerOptions o = offline::TrainerOptions::Paper();
  o.num_threads = static_cast<int>(state.range(1));
  Result<offline::MlpTrainer> t = offline::MlpTrainer::Create(shape, o);
  const int batch = static_cast<int>(state.range(2));
  const std::vector<float> x = RandomInput(shape.input_size(), batch);
  const std::vector<float> y = RandomInput(shape.total_output_size(), batch);
  std::vector<float> loss;
  for (auto _ : state) {
    const Status trained = t->TrainBatch({x.data(), shape.input_size(), batch},
                                         {y.data(), shape.total_output_size(), batch}, &loss);
    if (!trained.ok()) return state.SkipWithError(trained.ToString().c_str());
    benchmark::DoNotOptimize(loss.data());
  }
  state.SetItemsProcessed(state.iterations() * batch);
  // Forward + backward ~ 3x the forward FLOPs (minus the unneeded input
  // gradient of layer 0); reported on the nominal 3x basis.
  state.counters["GFLOP/s(3xfwd)"] = benchmark::Counter(
      3.0 * shape.FlopsPerFrame() * batch * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["lambda"] = kLambdas[state.range(0)];
}
BENCHMARK(BM_TrainBatch)
    ->Args({0, 2, 256})
    ->Args({2, 2, 256})
    ->Args({0, 1, 256})
    ->Args({0, 2, 20})
    ->ArgNames({"lambda_idx", "threads", "batch"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace mocapnet

BENCHMARK_MAIN();
