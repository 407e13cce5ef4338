#include "mocapnet/mlp_bank.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <random>
#include <thread>
#include <utility>

// ---------------------------------------------------------------------------
// The replacement functions below pair malloc/aligned_alloc with free, which
// is correct; GCC's -Wmismatched-new-delete cannot see that.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
// Heap allocation counter (replaces the global allocation functions of this
// test binary) so tests can assert that inference does not allocate.
namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](size_t n) { return ::operator new(n); }
void* operator new(size_t n, std::align_val_t a) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const size_t al = static_cast<size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}
void* operator new[](size_t n, std::align_val_t a) { return ::operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t, std::align_val_t) noexcept { std::free(p); }

namespace mocapnet {
namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::path(::testing::TempDir()) / ("mlp_bank_test_" + std::to_string(::getpid()) + "_" + name)).string();
}

MlpBankShape Shape(int e, std::vector<int> widths) {
  MlpBankShape s;
  s.num_encoders = e;
  s.widths = std::move(widths);
  return s;
}

MlpBankParameters RandomParams(const MlpBankShape& shape, uint32_t seed) {
  MlpBankParameters p = MlpBankParameters::Zeros(shape);
  std::mt19937 rng(seed);
  for (int l = 0; l < shape.num_layers(); ++l) {
    const float r = std::sqrt(3.0f / static_cast<float>(shape.widths[l]));
    std::uniform_real_distribution<float> u(-r, r), ub(-0.3f, 0.3f);
    for (float& w : p.weights[l]) w = u(rng);
    for (float& b : p.biases[l]) b = ub(rng);
  }
  return p;
}

std::vector<float> RandomInput(int rows, int cols, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.0f, 1.0f);
  std::vector<float> x(static_cast<size_t>(rows) * cols);
  for (float& v : x) v = n(rng);
  return x;
}

// The nearest bfloat16 to w (ties to the even one), found by comparing the
// two candidates in double: independent of the library's bit trick.
float NearestBFloat16(float w) {
  const uint32_t lo = std::bit_cast<uint32_t>(w) & 0xFFFF0000u;
  const float a = std::bit_cast<float>(lo), b = std::bit_cast<float>(lo + 0x10000u);
  const double da = std::abs(double(w) - a), db = std::abs(double(b) - w);
  if (da != db) return da < db ? a : b;
  return (lo >> 16) % 2 == 0 ? a : b;
}

// The documented int8 row (mlp_bank.h, NUMBERS): scale and levels.
float Int8RowScale(const float* row, int in) {
  float m = 0.0f;
  for (int k = 0; k < in; ++k) m = std::max(m, std::abs(row[k]));
  return m > 0.0f && m / 127.0f > 0.0f ? m / 127.0f : 1.0f;
}
float Int8Level(float w, float s) { return std::clamp(std::nearbyint(w / s), -127.0f, 127.0f); }

// The documented arithmetic of each weight kind, written out naively in
// float (this is the portable code the SIMD kernels must match bit for bit):
//   fp32, bf16: acc = bias; for k: acc = fma(w[k], x[k], acc); act(acc)
//   int8:       acc = 0;    for k: acc = fma(q[k], x[k], acc); act(fma(acc, s, bias))
std::vector<float> DocumentedForward(const MlpBankParameters& p, const std::vector<float>& x,
                                     int n, WeightKind kind = WeightKind::kFloat32) {
  const MlpBankShape& s = p.shape;
  const int E = s.num_encoders, L = s.num_layers();
  std::vector<float> y(static_cast<size_t>(s.total_output_size()) * n);
  for (int j = 0; j < n; ++j) {
    for (int e = 0; e < E; ++e) {
      std::vector<float> a(x.begin() + static_cast<size_t>(j) * s.input_size(),
                           x.begin() + static_cast<size_t>(j + 1) * s.input_size());
      for (int l = 0; l < L; ++l) {
        const int in = s.widths[l], out = s.widths[l + 1];
        std::vector<float> z(out);
        for (int o = 0; o < out; ++o) {
          const float bias = p.biases[l][static_cast<size_t>(e) * out + o];
          const float* w = &p.weights[l][p.WeightIndex(l, e, o, 0)];
          float acc = bias;
          if (kind == WeightKind::kFloat32) {
            for (int k = 0; k < in; ++k) acc = std::fma(w[k], a[k], acc);
          } else if (kind == WeightKind::kBFloat16) {
            for (int k = 0; k < in; ++k) acc = std::fma(NearestBFloat16(w[k]), a[k], acc);
          } else {
            const float scale = Int8RowScale(w, in);
            acc = 0.0f;
            for (int k = 0; k < in; ++k) acc = std::fma(Int8Level(w[k], scale), a[k], acc);
            acc = std::fma(acc, scale, bias);
          }
          z[o] = (l < L - 1) ? Selu(acc) : acc;
        }
        a = std::move(z);
      }
      for (int o = 0; o < s.output_size(); ++o) {
        y[static_cast<size_t>(j) * s.total_output_size() + e * s.output_size() + o] = a[o];
      }
    }
  }
  return y;
}

// The same network in double with exact SELU.
std::vector<double> DoubleForward(const MlpBankParameters& p, const std::vector<float>& x, int n) {
  const MlpBankShape& s = p.shape;
  const int E = s.num_encoders, L = s.num_layers();
  std::vector<double> y(static_cast<size_t>(s.total_output_size()) * n);
  const double lam = 1.0507009873554804934193349852946, alpha = 1.6732632423543772848170429916717;
  for (int j = 0; j < n; ++j) {
    for (int e = 0; e < E; ++e) {
      std::vector<double> a(x.begin() + static_cast<size_t>(j) * s.input_size(),
                            x.begin() + static_cast<size_t>(j + 1) * s.input_size());
      for (int l = 0; l < L; ++l) {
        const int in = s.widths[l], out = s.widths[l + 1];
        std::vector<double> z(out);
        for (int o = 0; o < out; ++o) {
          double acc = p.biases[l][static_cast<size_t>(e) * out + o];
          for (int k = 0; k < in; ++k) acc += double(p.weights[l][p.WeightIndex(l, e, o, k)]) * a[k];
          z[o] = (l < L - 1) ? (acc > 0 ? lam * acc : lam * alpha * std::expm1(acc)) : acc;
        }
        a = std::move(z);
      }
      for (int o = 0; o < s.output_size(); ++o) {
        y[static_cast<size_t>(j) * s.total_output_size() + e * s.output_size() + o] = a[o];
      }
    }
  }
  return y;
}

std::vector<float> RunBank(const MlpBank& bank, const std::vector<float>& x, int n) {
  std::vector<float> y(static_cast<size_t>(bank.shape().total_output_size()) * n, -777.0f);
  MlpBank::Workspace ws;
  Status s = bank.Forward({x.data(), bank.shape().input_size(), n},
                          {y.data(), bank.shape().total_output_size(), n}, &ws);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return y;
}

bool BitwiseEqual(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// Shapes exercising panel padding, stacked-row panels that straddle
// encoders, no hidden layer, one hidden layer and the paper's 4-stage form.
std::vector<MlpBankShape> TestShapes() {
  return {Shape(5, {37, 23, 17, 3}), Shape(3, {20, 16, 2}),   Shape(7, {5, 40, 40, 40, 2}),
          Shape(3, {9, 4}),          Shape(1, {13, 33, 1}),   Shape(4, {64, 32, 32, 32, 16}),
          Shape(2, {3, 1, 1, 1, 1})};
}

// --------------------------------------------------------------------- SELU

double ExactSelu(double z) {
  const double lam = 1.0507009873554804934193349852946, alpha = 1.6732632423543772848170429916717;
  return z > 0 ? lam * z : lam * alpha * std::expm1(z);
}

double UlpDistance(float got, double exact) {
  const float ref = static_cast<float>(exact);
  const float ulp = std::nextafter(std::abs(ref), std::numeric_limits<float>::infinity()) - std::abs(ref);
  return std::abs(static_cast<double>(got) - exact) / ulp;
}

TEST(SeluTest, WithinTwoUlpOfExact) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> wide(-30.0f, 30.0f), narrow(-1e-3f, 1e-3f);
  double worst = 0;
  for (int i = 0; i < 200000; ++i) {
    const float z = (i % 4 == 0) ? narrow(rng) : wide(rng);
    worst = std::max(worst, UlpDistance(Selu(z), ExactSelu(z)));
  }
  for (float z : {-1e-30f, -1e-7f, -0.34657f, -0.34658f, -1.0f, -10.0f, -17.0f, -19.99f, -20.0f,
                  -25.0f, -88.0f, 1e-30f, 3.0f}) {
    worst = std::max(worst, UlpDistance(Selu(z), ExactSelu(z)));
  }
  EXPECT_LE(worst, 2.0);
}

TEST(SeluTest, SpecialValues) {
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_TRUE(std::isnan(Selu(std::numeric_limits<float>::quiet_NaN())));
  EXPECT_EQ(Selu(inf), inf);
  EXPECT_EQ(Selu(-inf), -kSeluLambda * kSeluAlpha);
  EXPECT_EQ(Selu(0.0f), 0.0f);
  EXPECT_EQ(Selu(-0.0f), 0.0f);
  EXPECT_EQ(Selu(1.0f), kSeluLambda);
}

TEST(SeluTest, VectorEqualsScalarBitwise) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-25.0f, 5.0f);
  for (size_t n : {0, 1, 15, 16, 17, 100, 1031}) {
    std::vector<float> v(n);
    for (float& x : v) x = u(rng);
    if (n > 3) {
      v[0] = std::numeric_limits<float>::quiet_NaN();
      v[1] = -std::numeric_limits<float>::infinity();
      v[2] = -0.0f;
    }
    std::vector<float> w = v;
    SeluInPlace(w.data(), w.size());
    for (size_t i = 0; i < n; ++i) {
      const float s = Selu(v[i]);
      EXPECT_EQ(std::bit_cast<uint32_t>(w[i]), std::bit_cast<uint32_t>(s)) << i << " of " << n;
    }
  }
}

// -------------------------------------------------------------------- shape

TEST(MlpBankShapeTest, CountsForPaperSizedBank) {
  const MlpBankShape s = Shape(51, {749, 220, 220, 220, 2});
  EXPECT_TRUE(s.Validate().ok());
  EXPECT_EQ(s.EncoderParameterCount(), 749 * 220 + 220 + 2 * (220 * 220 + 220) + 220 * 2 + 2);
  EXPECT_EQ(s.EncoderParameterCount(), 262682);
  EXPECT_EQ(s.ParameterCount(), 51 * 262682);
  EXPECT_EQ(s.FlopsPerFrame(), 2LL * 51 * (749 * 220 + 2 * 220 * 220 + 220 * 2));
  EXPECT_EQ(s.num_hidden_layers(), 3);
  EXPECT_EQ(s.total_output_size(), 102);
  EXPECT_EQ(s.ToString(), "51 x [749, 220, 220, 220, 2]");
}

TEST(MlpBankShapeTest, RejectsInvalidShapes) {
  EXPECT_FALSE(Shape(0, {3, 2}).Validate().ok());
  EXPECT_FALSE(Shape(1, {3}).Validate().ok());
  EXPECT_FALSE(Shape(1, {3, 0, 2}).Validate().ok());
  EXPECT_FALSE(Shape(1, {3, -1, 2}).Validate().ok());
  EXPECT_FALSE(Shape(70000, {3, 2}).Validate().ok());
  EXPECT_FALSE(Shape(1, {1 << 21, 2}).Validate().ok());
  EXPECT_FALSE(Shape(1, {1 << 20, 1 << 20}).Validate().ok());  // 2^40 parameters
  EXPECT_TRUE(Shape(1, {1, 1}).Validate().ok());
}

// ------------------------------------------------------------------ forward

TEST(MlpBankTest, ForwardMatchesDocumentedArithmeticBitwise) {
  for (const MlpBankShape& shape : TestShapes()) {
    const MlpBankParameters p = RandomParams(shape, 1);
    Result<MlpBank> bank = MlpBank::Create(p);
    ASSERT_TRUE(bank.ok()) << bank.status().ToString();
    for (int n : {1, 2, 7, 13}) {
      const std::vector<float> x = RandomInput(shape.input_size(), n, 100 + n);
      EXPECT_TRUE(BitwiseEqual(RunBank(*bank, x, n), DocumentedForward(p, x, n)))
          << shape.ToString() << " N=" << n;
    }
  }
}

TEST(MlpBankTest, ForwardMatchesDoublePrecisionReference) {
  for (const MlpBankShape& shape : TestShapes()) {
    const MlpBankParameters p = RandomParams(shape, 2);
    Result<MlpBank> bank = MlpBank::Create(p);
    ASSERT_TRUE(bank.ok());
    const int n = 9;
    const std::vector<float> x = RandomInput(shape.input_size(), n, 5);
    const std::vector<float> y = RunBank(*bank, x, n);
    const std::vector<double> ref = DoubleForward(p, x, n);
    for (size_t i = 0; i < y.size(); ++i) {
      EXPECT_NEAR(y[i], ref[i], 2e-5 * (1.0 + std::abs(ref[i]))) << shape.ToString() << " " << i;
    }
  }
}

TEST(MlpBankTest, EveryWeightKindMatchesItsDocumentedArithmeticBitwise) {
  // The library's kernels (AVX-512 here; nn_portable_tests runs this test on
  // the scalar fallback) against the naive scalar loop: the same bits.
  for (WeightKind kind : kWeightKinds) {
    for (const MlpBankShape& shape : TestShapes()) {
      const MlpBankParameters p = RandomParams(shape, 1);
      Result<MlpBank> bank = MlpBank::Create(p, kind);
      ASSERT_TRUE(bank.ok()) << bank.status().ToString();
      EXPECT_EQ(bank->weight_kind(), kind);
      for (int n : {1, 2, 7, 13}) {
        const std::vector<float> x = RandomInput(shape.input_size(), n, 100 + n);
        EXPECT_TRUE(BitwiseEqual(RunBank(*bank, x, n), DocumentedForward(p, x, n, kind)))
            << WeightKindName(kind) << " " << shape.ToString() << " N=" << n;
      }
    }
  }
}

TEST(MlpBankTest, LighterWeightsStayCloseToFloat32) {
  // A paper-shaped encoder (749 -> 220 -> 220 -> 220 -> 2) with trained-like
  // weight scales: bf16 rounds each weight by at most 2^-9 relative, int8 by
  // half a step of max|row| / 127; through four layers the outputs must stay
  // within a few percent of the output scale (a wrong scale, row or rounding
  // shows as errors of the outputs' own size).
  const MlpBankShape shape = Shape(4, {749, 220, 220, 220, 2});
  const MlpBankParameters p = RandomParams(shape, 21);
  const int n = 16;
  const std::vector<float> x = RandomInput(shape.input_size(), n, 22);
  const std::vector<float> ref = RunBank(*MlpBank::Create(p), x, n);
  double scale = 0;
  for (float v : ref) scale = std::max(scale, std::abs(double(v)));
  ASSERT_GT(scale, 0.1);
  for (auto [kind, bound] : {std::pair{WeightKind::kBFloat16, 0.01}, std::pair{WeightKind::kInt8, 0.03}}) {
    const std::vector<float> y = RunBank(*MlpBank::Create(p, kind), x, n);
    double worst = 0;
    for (size_t i = 0; i < y.size(); ++i) worst = std::max(worst, std::abs(double(y[i]) - ref[i]));
    EXPECT_LT(worst, bound * scale) << WeightKindName(kind);
    EXPECT_GT(worst, 0.0) << WeightKindName(kind) << " computed as fp32";
  }
}

TEST(MlpBankTest, ExportedLighterWeightsAreTheOnesComputedWith) {
  const MlpBankShape shape = Shape(3, {37, 23, 17, 3});
  const MlpBankParameters p = RandomParams(shape, 23);
  const MlpBankParameters b = MlpBank::Create(p, WeightKind::kBFloat16)->ExportParameters();
  const MlpBankParameters q = MlpBank::Create(p, WeightKind::kInt8)->ExportParameters();
  for (int l = 0; l < shape.num_layers(); ++l) {
    const int in = shape.widths[l];
    for (size_t i = 0; i < p.weights[l].size(); ++i) {
      ASSERT_EQ(b.weights[l][i], NearestBFloat16(p.weights[l][i])) << l << " " << i;
      const float s = Int8RowScale(&p.weights[l][i / in * in], in);
      ASSERT_EQ(q.weights[l][i], Int8Level(p.weights[l][i], s) * s) << l << " " << i;
    }
    EXPECT_TRUE(BitwiseEqual(b.biases[l], p.biases[l]));
    EXPECT_TRUE(BitwiseEqual(q.biases[l], p.biases[l]));
  }
}

TEST(MlpBankTest, WeightKindsAreNamedAndUnknownNamesRefused) {
  for (WeightKind kind : kWeightKinds) {
    Result<WeightKind> parsed = ParseWeightKind(WeightKindName(kind), "--weights");
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, kind);
  }
  for (const char* bad : {"fp16", "", "INT8", "int8 "}) {
    Result<WeightKind> r = ParseWeightKind(bad, "--weights");
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.status().code(), Status::Code::kInvalidArgument);
    EXPECT_NE(r.status().message().find("--weights"), std::string::npos) << r.status().ToString();
    EXPECT_NE(r.status().message().find("'" + std::string(bad) + "'"), std::string::npos) << r.status().ToString();
  }
}

TEST(MlpBankTest, Bfloat16OverflowIsRefused) {
  MlpBankParameters p = RandomParams(Shape(2, {4, 3, 2}), 24);
  p.weights[1][p.WeightIndex(1, 1, 0, 2)] = std::numeric_limits<float>::max();
  EXPECT_TRUE(MlpBank::Create(p, WeightKind::kFloat32).ok());
  EXPECT_TRUE(MlpBank::Create(p, WeightKind::kInt8).ok());
  Result<MlpBank> r = MlpBank::Create(p, WeightKind::kBFloat16);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("layer 1 (encoder 1, row 0)"), std::string::npos) << r.status().ToString();
}

TEST(MlpBankTest, BatchEqualsSingleFrameBitwise) {
  for (WeightKind kind : kWeightKinds)
  for (const MlpBankShape& shape : TestShapes()) {
    Result<MlpBank> bank = MlpBank::Create(RandomParams(shape, 3), kind);
    ASSERT_TRUE(bank.ok());
    const int in = shape.input_size(), out = shape.total_output_size();
    for (int n : {2, 3, 5, 6, 7, 12, 64, 129, 300}) {
      const std::vector<float> x = RandomInput(in, n, 1000 + n);
      const std::vector<float> y = RunBank(*bank, x, n);
      MlpBank::Workspace ws;
      std::vector<float> one(out);
      for (int j = 0; j < n; ++j) {
        ASSERT_TRUE(bank->ForwardFrame({x.data() + static_cast<size_t>(j) * in, static_cast<size_t>(in)},
                                       one, &ws)
                        .ok());
        ASSERT_EQ(std::memcmp(one.data(), y.data() + static_cast<size_t>(j) * out, out * sizeof(float)), 0)
            << WeightKindName(kind) << " " << shape.ToString() << " N=" << n << " frame " << j;
      }
    }
  }
}

TEST(MlpBankTest, EncoderRangeMatchesFullForwardAndWritesOnlyItsRows) {
  for (WeightKind kind : kWeightKinds)
  for (const MlpBankShape& shape : TestShapes()) {
    Result<MlpBank> bank = MlpBank::Create(RandomParams(shape, 4), kind);
    ASSERT_TRUE(bank.ok());
    const int n = 10, E = shape.num_encoders, d = shape.output_size();
    const int rows = shape.total_output_size();
    const std::vector<float> x = RandomInput(shape.input_size(), n, 9);
    const std::vector<float> full = RunBank(*bank, x, n);
    for (int first = 0; first < E; ++first) {
      for (int count = 1; first + count <= E; ++count) {
        std::vector<float> y(full.size(), -777.0f);
        MlpBank::Workspace ws;
        ASSERT_TRUE(bank->Forward({x.data(), shape.input_size(), n}, {y.data(), rows, n}, &ws,
                                  {first, count})
                        .ok());
        for (int j = 0; j < n; ++j) {
          for (int r = 0; r < rows; ++r) {
            const size_t i = static_cast<size_t>(j) * rows + r;
            const int e = r / d;
            if (e >= first && e < first + count) {
              ASSERT_EQ(std::bit_cast<uint32_t>(y[i]), std::bit_cast<uint32_t>(full[i]));
            } else {
              ASSERT_EQ(y[i], -777.0f) << "row of encoder " << e << " was written";
            }
          }
        }
      }
    }
  }
}

TEST(MlpBankTest, NoHeapAllocationInSteadyState) {
  const MlpBankShape shape = Shape(6, {50, 30, 30, 30, 2});
  Result<MlpBank> bank = MlpBank::Create(RandomParams(shape, 5));
  ASSERT_TRUE(bank.ok());
  const std::vector<float> x = RandomInput(shape.input_size(), 300, 1);
  std::vector<float> y(static_cast<size_t>(shape.total_output_size()) * 300);
  const ConstMatrixView in{x.data(), shape.input_size(), 0};
  MlpBank::Workspace ws;
  ws.Reserve(*bank, 64);
  const size_t reserved = ws.capacity_bytes();
  EXPECT_EQ(reserved, MlpBank::Workspace::BytesFor(*bank, 64));
  long before = g_allocations.load();
  for (int n : {1, 5, 64, 17, 1}) {
    ASSERT_TRUE(bank->Forward({x.data(), in.rows, n}, {y.data(), shape.total_output_size(), n}, &ws).ok());
    ASSERT_TRUE(bank->ForwardFrame({x.data(), 50}, {y.data(), 12}, &ws).ok());
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_EQ(ws.capacity_bytes(), reserved);
  // Growing past the reservation allocates once, then never again; beyond
  // kMaxFramesPerChunk frames the workspace does not grow.
  ASSERT_TRUE(bank->Forward({x.data(), 50, 300}, {y.data(), 12, 300}, &ws).ok());
  EXPECT_EQ(ws.capacity_bytes(), MlpBank::Workspace::BytesFor(*bank, MlpBank::kMaxFramesPerChunk));
  before = g_allocations.load();
  for (int n : {300, 129, 128, 2}) {
    ASSERT_TRUE(bank->Forward({x.data(), 50, n}, {y.data(), 12, n}, &ws).ok());
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
}

TEST(MlpBankTest, ConcurrentForwardOnSharedBank) {
  const MlpBankShape shape = Shape(8, {40, 24, 24, 24, 2});
  Result<MlpBank> bank_or = MlpBank::Create(RandomParams(shape, 6));
  ASSERT_TRUE(bank_or.ok());
  const MlpBank& bank = *bank_or;
  const int n = 33;
  const std::vector<float> x = RandomInput(40, n, 2);
  const std::vector<float> expected = RunBank(bank, x, n);
  std::vector<std::vector<float>> got(4, std::vector<float>(expected.size()));
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      MlpBank::Workspace ws;
      for (int rep = 0; rep < 20; ++rep) {
        EXPECT_TRUE(bank.Forward({x.data(), 40, n}, {got[t].data(), 16, n}, &ws).ok());
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (int t = 0; t < 4; ++t) EXPECT_TRUE(BitwiseEqual(got[t], expected));
  // Two threads splitting the encoders into one output matrix.
  std::vector<float> split(expected.size(), 0.0f);
  std::thread a([&] {
    MlpBank::Workspace ws;
    EXPECT_TRUE(bank.Forward({x.data(), 40, n}, {split.data(), 16, n}, &ws, {0, 3}).ok());
  });
  std::thread b([&] {
    MlpBank::Workspace ws;
    EXPECT_TRUE(bank.Forward({x.data(), 40, n}, {split.data(), 16, n}, &ws, {3, 5}).ok());
  });
  a.join();
  b.join();
  EXPECT_TRUE(BitwiseEqual(split, expected));
}

TEST(MlpBankTest, ForwardRejectsBadArguments) {
  const MlpBankShape shape = Shape(2, {4, 3, 2});
  Result<MlpBank> bank = MlpBank::Create(RandomParams(shape, 7));
  ASSERT_TRUE(bank.ok());
  std::vector<float> x(8), y(8);
  MlpBank::Workspace ws;
  EXPECT_TRUE(bank->Forward({x.data(), 4, 2}, {y.data(), 4, 2}, &ws).ok());
  EXPECT_EQ(bank->Forward({x.data(), 4, 2}, {y.data(), 4, 2}, nullptr).code(),
            Status::Code::kInvalidArgument);
  EXPECT_EQ(bank->Forward({x.data(), 3, 2}, {y.data(), 4, 2}, &ws).code(),
            Status::Code::kInvalidArgument);
  EXPECT_EQ(bank->Forward({x.data(), 4, 2}, {y.data(), 2, 2}, &ws).code(),
            Status::Code::kInvalidArgument);
  EXPECT_EQ(bank->Forward({x.data(), 4, 2}, {y.data(), 4, 1}, &ws).code(),
            Status::Code::kInvalidArgument);
  EXPECT_EQ(bank->Forward({nullptr, 4, 2}, {y.data(), 4, 2}, &ws).code(),
            Status::Code::kInvalidArgument);
  EXPECT_EQ(bank->Forward({x.data(), 4, 2}, {y.data(), 4, 2}, &ws, {1, 2}).code(),
            Status::Code::kInvalidArgument);
  EXPECT_EQ(bank->Forward({x.data(), 4, 2}, {y.data(), 4, 2}, &ws, {-1, 1}).code(),
            Status::Code::kInvalidArgument);
  EXPECT_TRUE(bank->Forward({nullptr, 4, 0}, {nullptr, 4, 0}, &ws).ok());
  EXPECT_EQ(bank->ForwardFrame({x.data(), 3}, {y.data(), 4}, &ws).code(),
            Status::Code::kInvalidArgument);
}

TEST(MlpBankTest, CreateValidatesParameters) {
  const MlpBankShape shape = Shape(3, {5, 4, 2});
  MlpBankParameters p = RandomParams(shape, 8);
  EXPECT_TRUE(MlpBank::Create(p).ok());
  MlpBankParameters nan = p;
  nan.weights[1][nan.WeightIndex(1, 2, 1, 3)] = std::numeric_limits<float>::quiet_NaN();
  Result<MlpBank> r = MlpBank::Create(nan);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("encoder 2, row 1, col 3"), std::string::npos)
      << r.status().ToString();
  MlpBankParameters inf = p;
  inf.biases[0][5] = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(MlpBank::Create(inf).ok());
  MlpBankParameters small = p;
  small.weights[0].pop_back();
  EXPECT_FALSE(MlpBank::Create(small).ok());
  MlpBankParameters layers = p;
  layers.biases.pop_back();
  EXPECT_FALSE(MlpBank::Create(layers).ok());
}

// -------------------------------------------------------------- persistence

TEST(MlpBankTest, SaveLoadIsBitExact) {
  for (const MlpBankShape& shape : TestShapes()) {
    const MlpBankParameters p = RandomParams(shape, 9);
    Result<MlpBank> bank = MlpBank::Create(p);
    ASSERT_TRUE(bank.ok());
    const std::string path = TempPath("bank.mnt");
    ASSERT_TRUE(bank->Save(path).ok());
    Result<MlpBank> loaded = MlpBank::Load(path, shape);
    ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
    EXPECT_EQ(loaded->shape(), shape);
    const MlpBankParameters q = loaded->ExportParameters();
    for (int l = 0; l < shape.num_layers(); ++l) {
      EXPECT_TRUE(BitwiseEqual(p.weights[l], q.weights[l])) << l;
      EXPECT_TRUE(BitwiseEqual(p.biases[l], q.biases[l])) << l;
    }
    const std::vector<float> x = RandomInput(shape.input_size(), 5, 1);
    EXPECT_TRUE(BitwiseEqual(RunBank(*bank, x, 5), RunBank(*loaded, x, 5)));
  }
}

TEST(MlpBankTest, SeveralBanksInOneFileWithPrefixes) {
  Result<MlpBank> hip = MlpBank::Create(RandomParams(Shape(3, {17, 10, 10, 1}), 1));
  Result<MlpBank> angles = MlpBank::Create(RandomParams(Shape(5, {17, 12, 12, 12, 2}), 2));
  ASSERT_TRUE(hip.ok() && angles.ok());
  TensorFileWriter w;
  ASSERT_TRUE(hip->AppendTo(&w, "hip/").ok());
  ASSERT_TRUE(angles->AppendTo(&w, "angles/").ok());
  EXPECT_EQ(hip->AppendTo(&w, "hip/").code(), Status::Code::kInvalidArgument);  // duplicate
  Result<TensorFile> f = TensorFile::Parse(w.Serialize(), "two-banks");
  ASSERT_TRUE(f.ok());
  Result<MlpBank> h = MlpBank::FromTensorFile(*f, "hip/");
  Result<MlpBank> a = MlpBank::FromTensorFile(*f, "angles/");
  ASSERT_TRUE(h.ok() && a.ok());
  EXPECT_EQ(h->shape(), hip->shape());
  EXPECT_EQ(a->shape(), angles->shape());
  EXPECT_EQ(MlpBank::FromTensorFile(*f, "").status().code(), Status::Code::kNotFound);
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
void WriteAll(const std::string& path, const std::string& s) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(s.data(), static_cast<std::streamsize>(s.size()));
}

TEST(MlpBankTest, LoadRefusesTruncatedAndCorruptedFiles) {
  Result<MlpBank> bank = MlpBank::Create(RandomParams(Shape(3, {20, 16, 16, 2}), 10));
  ASSERT_TRUE(bank.ok());
  const std::string path = TempPath("corrupt.mnt");
  ASSERT_TRUE(bank->Save(path).ok());
  const std::string good = ReadAll(path);
  std::mt19937 rng(5);
  for (int trial = 0; trial < 40; ++trial) {
    WriteAll(path, good.substr(0, rng() % good.size()));
    Result<MlpBank> r = MlpBank::Load(path);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), Status::Code::kCorrupt);
    EXPECT_NE(r.status().message().find(path), std::string::npos);
  }
  for (int trial = 0; trial < 200; ++trial) {
    std::string bad = good;
    bad[rng() % bad.size()] ^= static_cast<char>(1 << (rng() % 8));
    WriteAll(path, bad);
    Result<MlpBank> r = MlpBank::Load(path);
    ASSERT_FALSE(r.ok()) << trial;
    EXPECT_EQ(r.status().code(), Status::Code::kCorrupt);
  }
  std::string magic = good;
  magic[2] = 'x';
  WriteAll(path, magic);
  EXPECT_NE(MlpBank::Load(path).status().message().find("magic"), std::string::npos);
  EXPECT_EQ(MlpBank::Load(TempPath("missing.mnt")).status().code(), Status::Code::kNotFound);
}

// Writes bank tensors by hand (valid container, bad contents).
struct HandMade {
  std::vector<int32_t> widths = {4, 3, 2};
  int32_t num = 2;
  int32_t version = 1;
  std::vector<std::vector<int64_t>> wdims = {{2, 3, 4}, {2, 2, 3}};
  std::vector<std::vector<int64_t>> bdims = {{2, 3}, {2, 2}};
  float poison = 0.0f;  // written into layer1.weight[0] if non-zero
  bool extra_layer = false;

  std::string Image() const {
    TensorFileWriter w;
    EXPECT_TRUE(w.AddInt32("mlp_bank.version", {1}, {&version, 1}).ok());
    EXPECT_TRUE(w.AddInt32("mlp_bank.num_encoders", {1}, {&num, 1}).ok());
    EXPECT_TRUE(w.AddInt32("mlp_bank.widths", {static_cast<int64_t>(widths.size())}, widths).ok());
    for (size_t l = 0; l < wdims.size(); ++l) {
      auto count = [](const std::vector<int64_t>& d) {
        int64_t n = 1;
        for (int64_t v : d) n *= v;
        return static_cast<size_t>(n);
      };
      std::vector<float> wv(count(wdims[l]), 0.1f), bv(count(bdims[l]), 0.0f);
      if (l == 1 && poison != 0.0f) wv[0] = poison;
      EXPECT_TRUE(w.AddFloat32("layer" + std::to_string(l) + ".weight", wdims[l], wv).ok());
      EXPECT_TRUE(w.AddFloat32("layer" + std::to_string(l) + ".bias", bdims[l], bv).ok());
    }
    if (extra_layer) {
      const std::vector<float> v(2 * 2 * 2, 0.0f);
      EXPECT_TRUE(w.AddFloat32("layer2.weight", {2, 2, 2}, v).ok());
    }
    return w.Serialize();
  }
  Result<MlpBank> Load() const {
    Result<TensorFile> f = TensorFile::Parse(Image(), "hand.mnt");
    EXPECT_TRUE(f.ok());
    return MlpBank::FromTensorFile(*f);
  }
};

TEST(MlpBankTest, LoadValidatesShapesAndValues) {
  EXPECT_TRUE(HandMade().Load().ok());

  HandMade wrong_dims;
  wrong_dims.wdims[1] = {2, 3, 3};
  Result<MlpBank> r = wrong_dims.Load();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kCorrupt);
  EXPECT_NE(r.status().message().find("layer1.weight"), std::string::npos) << r.status().ToString();
  EXPECT_NE(r.status().message().find("hand.mnt"), std::string::npos);

  HandMade wrong_bias;
  wrong_bias.bdims[0] = {3, 2};
  EXPECT_EQ(wrong_bias.Load().status().code(), Status::Code::kCorrupt);

  HandMade wrong_e;
  wrong_e.num = 3;  // tensors hold 2 encoders
  EXPECT_EQ(wrong_e.Load().status().code(), Status::Code::kCorrupt);

  for (float poison : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    HandMade bad;
    bad.poison = poison;
    r = bad.Load();
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), Status::Code::kCorrupt);
    EXPECT_NE(r.status().message().find("not finite"), std::string::npos) << r.status().ToString();
  }

  HandMade extra;
  extra.extra_layer = true;
  EXPECT_EQ(extra.Load().status().code(), Status::Code::kCorrupt);

  HandMade bad_widths;
  bad_widths.widths = {4, 0, 2};
  EXPECT_EQ(bad_widths.Load().status().code(), Status::Code::kCorrupt);

  HandMade future;
  future.version = 2;
  r = future.Load();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("version"), std::string::npos);

  HandMade missing;
  missing.wdims.pop_back();
  missing.bdims.pop_back();
  EXPECT_EQ(missing.Load().status().code(), Status::Code::kNotFound);

  // A valid file whose shape differs from what the caller expects.
  Result<MlpBank> bank = MlpBank::Create(RandomParams(Shape(2, {4, 3, 2}), 1));
  ASSERT_TRUE(bank.ok());
  const std::string path = TempPath("expected.mnt");
  ASSERT_TRUE(bank->Save(path).ok());
  EXPECT_TRUE(MlpBank::Load(path, Shape(2, {4, 3, 2})).ok());
  r = MlpBank::Load(path, Shape(2, {4, 5, 2}));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kInvalidArgument);
  EXPECT_NE(r.status().message().find("expected 2 x [4, 5, 2]"), std::string::npos)
      << r.status().ToString();
  EXPECT_EQ(MlpBank::Load(path, Shape(3, {4, 3, 2})).status().code(), Status::Code::kInvalidArgument);
}

}  // namespace
}  // namespace mocapnet
