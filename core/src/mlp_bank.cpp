// MlpBank implementation: packed 16-row weight panels (float32, bfloat16 or
// int8) and a register-blocked float32 FMA kernel with a fused bias (+ row
// scale) + SELU epilogue.
//
// This file must be compiled with IEEE float semantics and without FMA
// contraction (-ffp-contract=off, set by nn.cmake): every multiply-add that
// should be fused is written as an explicit fma, so the AVX-512, AVX2 and
// scalar code paths produce the same bits.
#include "mocapnet/mlp_bank.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <new>
#include <type_traits>
#include <utility>

#if defined(__AVX512F__) || (defined(__AVX2__) && defined(__FMA__))
// GCC 12 warns about the deliberately undefined pass-through operand inside
// its own AVX-512 intrinsic headers (GCC PR 105593); the code is fine.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>
#endif

namespace mocapnet {

namespace {

// ------------------------------------------------------------------ SELU
//
// e^x - 1 for x <= 0, computed as 2^n * expm1(r) + (2^n - 1) with
// x = n ln2 + r, |r| <= ln2/2, expm1(r) = r + r^2 P(r) (Taylor, degree 5).
// The same sequence of IEEE operations is used by the scalar and the vector
// versions, so they agree bit for bit.

constexpr float kLambdaAlpha = kSeluLambda * kSeluAlpha;
constexpr float kLog2e = 1.44269504088896341f;
constexpr float kRoundMagic = 12582912.0f;  // 1.5 * 2^23
constexpr float kLn2Hi = 0.693359375f;      // few bits: n * kLn2Hi is exact
constexpr float kLn2Lo = -2.12194440e-4f;
constexpr float kNegClamp = -20.0f;  // e^-20 - 1 rounds to -1 in float
constexpr float kP0 = 1.0f / 2.0f;
constexpr float kP1 = 1.0f / 6.0f;
constexpr float kP2 = 1.0f / 24.0f;
constexpr float kP3 = 1.0f / 120.0f;
constexpr float kP4 = 1.0f / 720.0f;
constexpr float kP5 = 1.0f / 5040.0f;

inline float SeluScalar(float x) {
  const float xc = x > kNegClamp ? x : kNegClamp;  // max(x, clamp); NaN -> clamp
  const float t = std::fma(xc, kLog2e, kRoundMagic);
  const float n = t - kRoundMagic;
  float r = std::fma(n, -kLn2Hi, xc);
  r = std::fma(n, -kLn2Lo, r);
  float p = kP5;
  p = std::fma(p, r, kP4);
  p = std::fma(p, r, kP3);
  p = std::fma(p, r, kP2);
  p = std::fma(p, r, kP1);
  p = std::fma(p, r, kP0);
  const float r2 = r * r;
  const float em1 = std::fma(r2, p, r);
  const int32_t ni = std::bit_cast<int32_t>(t) - std::bit_cast<int32_t>(kRoundMagic);
  const float s = std::bit_cast<float>((ni + 127) << 23);
  const float sm1 = s - 1.0f;
  const float neg = std::fma(s, em1, sm1) * kLambdaAlpha;
  const float pos = x * kSeluLambda;
  return x <= 0.0f ? neg : pos;  // NaN -> pos (NaN)
}

// --------------------------------------------------------- SIMD wrappers

#if defined(__AVX512F__)
struct Simd {
  static constexpr int kWidth = 16;
  using V = __m512;
  static V Load(const float* p) { return _mm512_loadu_ps(p); }
  static V Set1(float x) { return _mm512_set1_ps(x); }
  static void Store(float* p, V v) { _mm512_storeu_ps(p, v); }
  static V Fma(V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); }
  // 16 bfloat16 / int8 weights widened to float32 (exact).
  static V Load(const uint16_t* p) {
    const __m256i h = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
    return _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_cvtepu16_epi32(h), 16));
  }
  static V Load(const int8_t* p) {
    return _mm512_cvtepi32_ps(_mm512_cvtepi8_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p))));
  }
  static V Selu(V x) {
    const V xc = _mm512_max_ps(x, Set1(kNegClamp));
    const V t = Fma(xc, Set1(kLog2e), Set1(kRoundMagic));
    const V n = _mm512_sub_ps(t, Set1(kRoundMagic));
    V r = Fma(n, Set1(-kLn2Hi), xc);
    r = Fma(n, Set1(-kLn2Lo), r);
    V p = Set1(kP5);
    p = Fma(p, r, Set1(kP4));
    p = Fma(p, r, Set1(kP3));
    p = Fma(p, r, Set1(kP2));
    p = Fma(p, r, Set1(kP1));
    p = Fma(p, r, Set1(kP0));
    const V r2 = _mm512_mul_ps(r, r);
    const V em1 = Fma(r2, p, r);
    const __m512i ni = _mm512_sub_epi32(_mm512_castps_si512(t),
                                        _mm512_set1_epi32(std::bit_cast<int32_t>(kRoundMagic)));
    const V s = _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_add_epi32(ni, _mm512_set1_epi32(127)), 23));
    const V sm1 = _mm512_sub_ps(s, Set1(1.0f));
    const V neg = _mm512_mul_ps(Fma(s, em1, sm1), Set1(kLambdaAlpha));
    const V pos = _mm512_mul_ps(x, Set1(kSeluLambda));
    const __mmask16 le = _mm512_cmp_ps_mask(x, _mm512_setzero_ps(), _CMP_LE_OQ);
    return _mm512_mask_blend_ps(le, pos, neg);
  }
};
// Register tiles: kMP panels x kNC columns for N > 1, kMP1 panels for N == 1.
constexpr int kMP = 4;
constexpr int kNC = 6;
constexpr int kMP1 = 8;
#elif defined(__AVX2__) && defined(__FMA__)
struct Simd {
  static constexpr int kWidth = 8;
  using V = __m256;
  static V Load(const float* p) { return _mm256_loadu_ps(p); }
  static V Set1(float x) { return _mm256_set1_ps(x); }
  static void Store(float* p, V v) { _mm256_storeu_ps(p, v); }
  static V Fma(V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); }
  static V Load(const uint16_t* p) {
    const __m128i h = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
    return _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_cvtepu16_epi32(h), 16));
  }
  static V Load(const int8_t* p) {
    return _mm256_cvtepi32_ps(_mm256_cvtepi8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p))));
  }
  static V Selu(V x) {
    const V xc = _mm256_max_ps(x, Set1(kNegClamp));
    const V t = Fma(xc, Set1(kLog2e), Set1(kRoundMagic));
    const V n = _mm256_sub_ps(t, Set1(kRoundMagic));
    V r = Fma(n, Set1(-kLn2Hi), xc);
    r = Fma(n, Set1(-kLn2Lo), r);
    V p = Set1(kP5);
    p = Fma(p, r, Set1(kP4));
    p = Fma(p, r, Set1(kP3));
    p = Fma(p, r, Set1(kP2));
    p = Fma(p, r, Set1(kP1));
    p = Fma(p, r, Set1(kP0));
    const V r2 = _mm256_mul_ps(r, r);
    const V em1 = Fma(r2, p, r);
    const __m256i ni = _mm256_sub_epi32(_mm256_castps_si256(t),
                                        _mm256_set1_epi32(std::bit_cast<int32_t>(kRoundMagic)));
    const V s = _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_add_epi32(ni, _mm256_set1_epi32(127)), 23));
    const V sm1 = _mm256_sub_ps(s, Set1(1.0f));
    const V neg = _mm256_mul_ps(Fma(s, em1, sm1), Set1(kLambdaAlpha));
    const V pos = _mm256_mul_ps(x, Set1(kSeluLambda));
    const V le = _mm256_cmp_ps(x, _mm256_setzero_ps(), _CMP_LE_OQ);
    return _mm256_blendv_ps(pos, neg, le);
  }
};
constexpr int kMP = 1;
constexpr int kNC = 6;
constexpr int kMP1 = 4;
#else
struct Simd {
  static constexpr int kWidth = 1;
  using V = float;
  static V Load(const float* p) { return *p; }
  static V Set1(float x) { return x; }
  static void Store(float* p, V v) { *p = v; }
  static V Fma(V a, V b, V c) { return std::fma(a, b, c); }
  static V Load(const uint16_t* p) { return std::bit_cast<float>(static_cast<uint32_t>(*p) << 16); }
  static V Load(const int8_t* p) { return static_cast<float>(*p); }
  static V Selu(V x) { return SeluScalar(x); }
};
constexpr int kMP = 1;
constexpr int kNC = 4;
constexpr int kMP1 = 1;
#endif

constexpr int kPanel = 16;                      // rows per packed panel
constexpr int kPV = kPanel / Simd::kWidth;      // vectors per panel row-slice
static_assert(kPanel % Simd::kWidth == 0);
constexpr int kMaxMP = kMP > kMP1 ? kMP : kMP1;
constexpr size_t kAlign = 64;
constexpr size_t kGroupBytes = 256 * 1024;

int RoundUp(int v, int m) { return (v + m - 1) / m * m; }

// The weight element of each kind: float, bfloat16 bits, int8.
template <WeightKind> struct WeightOf;
template <> struct WeightOf<WeightKind::kFloat32> { using T = float; };
template <> struct WeightOf<WeightKind::kBFloat16> { using T = uint16_t; };
template <> struct WeightOf<WeightKind::kInt8> { using T = int8_t; };

// out[j*ldo + r] = act(bias[r] + sum_k w[r][k] * x[j*ldx + k]) for r in
// [0, MP*kPanel), j in [0, NC) (int8: act(fma(sum_k q[r][k] * x[..], s[r],
// bias[r])), the sum from 0). `w` points at MP consecutive panels, each K x
// kPanel (k-major), `panel_stride` elements apart; `scale` is read for int8
// only.
template <typename T>
using KernelFn = void (*)(const T* w, size_t panel_stride, int K, const float* bias, const float* scale,
                          const float* x, size_t ldx, float* out, size_t ldo);

template <typename T, int MP, int NC, bool kSelu>
void Kernel(const T* __restrict w, size_t panel_stride, int K, const float* __restrict bias,
            const float* __restrict scale, const float* __restrict x, size_t ldx, float* __restrict out,
            size_t ldo) {
  using V = Simd::V;
  constexpr int R = MP * kPV;
  constexpr int W = Simd::kWidth;
  constexpr bool kScaled = std::is_same_v<T, int8_t>;
  V acc[R][NC];
#pragma GCC unroll 32
  for (int r = 0; r < R; ++r) {
    const V b = kScaled ? Simd::Set1(0.0f) : Simd::Load(bias + r * W);
#pragma GCC unroll 8
    for (int j = 0; j < NC; ++j) acc[r][j] = b;
  }
  const float* xs[NC];
#pragma GCC unroll 8
  for (int j = 0; j < NC; ++j) xs[j] = x + j * ldx;
  for (int k = 0; k < K; ++k) {
    V wv[R];
#pragma GCC unroll 32
    for (int p = 0; p < MP; ++p) {
#pragma GCC unroll 16
      for (int v = 0; v < kPV; ++v) {
        wv[p * kPV + v] = Simd::Load(w + p * panel_stride + static_cast<size_t>(k) * kPanel + v * W);
      }
    }
#pragma GCC unroll 8
    for (int j = 0; j < NC; ++j) {
      const V xb = Simd::Set1(xs[j][k]);
#pragma GCC unroll 32
      for (int r = 0; r < R; ++r) acc[r][j] = Simd::Fma(wv[r], xb, acc[r][j]);
    }
  }
#pragma GCC unroll 8
  for (int j = 0; j < NC; ++j) {
#pragma GCC unroll 32
    for (int r = 0; r < R; ++r) {
      const int p = r / kPV, v = r % kPV;
      V a = acc[r][j];
      if constexpr (kScaled) a = Simd::Fma(a, Simd::Load(scale + r * W), Simd::Load(bias + r * W));
      Simd::Store(out + j * ldo + p * kPanel + v * W, kSelu ? Simd::Selu(a) : a);
    }
  }
}

// Kernel table [selu][mp][nc] of one weight element type.
template <typename T>
struct KernelTable {
  KernelFn<T> fn[2][kMaxMP + 1][kNC + 1] = {};
};

template <typename T, int MP, int NC>
constexpr void FillOne(KernelTable<T>& t) {
  t.fn[0][MP][NC] = &Kernel<T, MP, NC, false>;
  t.fn[1][MP][NC] = &Kernel<T, MP, NC, true>;
}
// Multi-column kernels up to kMP panels; single-column ones up to kMP1.
template <typename T, int MP, int... NCs>
constexpr void FillMP(KernelTable<T>& t, std::integer_sequence<int, NCs...>) {
  if constexpr (MP <= kMP) {
    (FillOne<T, MP, NCs + 1>(t), ...);
  } else {
    FillOne<T, MP, 1>(t);
  }
}
template <typename T, int... MPs>
constexpr KernelTable<T> MakeTable(std::integer_sequence<int, MPs...>) {
  KernelTable<T> t;
  (FillMP<T, MPs + 1>(t, std::make_integer_sequence<int, kNC>()), ...);
  return t;
}
template <typename T>
constexpr KernelTable<T> kKernels = MakeTable<T>(std::make_integer_sequence<int, kMaxMP>());

// One layer over packed panels:
//   out[j*ldo + r] = act(bias[r] + W[r, :] . x[j*ldx + :]),  r < panels*16
// (int8: with the row scales, see Kernel).
template <typename T>
void PanelGemm(const T* w, int panels, int K, const float* bias, const float* scale, const float* x,
               size_t ldx, int n, float* out, size_t ldo, bool selu) {
  if (n <= 0 || panels <= 0) return;
  const size_t panel_stride = static_cast<size_t>(K) * kPanel;
  const KernelTable<T>& kernels = kKernels<T>;
  if (n == 1) {
    for (int p0 = 0; p0 < panels; p0 += kMP1) {
      const int mp = std::min(kMP1, panels - p0);
      kernels.fn[selu][mp][1](w + p0 * panel_stride, panel_stride, K, bias + p0 * kPanel,
                              scale + p0 * kPanel, x, ldx, out + p0 * kPanel, ldo);
    }
    return;
  }
  // Split the columns into tiles of (nearly) equal width <= kNC.
  const int tiles = (n + kNC - 1) / kNC;
  const int base = n / tiles, extra = n % tiles;
  // Panel blocks outermost: a block of kMP panels stays in L2 while every
  // column tile streams past it.
  for (int p0 = 0; p0 < panels; p0 += kMP) {
    const int mp = std::min(kMP, panels - p0);
    const T* wp = w + p0 * panel_stride;
    const float* bp = bias + p0 * kPanel;
    const float* sp = scale + p0 * kPanel;
    int j0 = 0;
    for (int t = 0; t < tiles; ++t) {
      const int nc = base + (t < extra ? 1 : 0);
      kernels.fn[selu][mp][nc](wp, panel_stride, K, bp, sp, x + j0 * ldx, ldx,
                               out + j0 * ldo + p0 * kPanel, ldo);
      j0 += nc;
    }
  }
}

float* AlignedAlloc(size_t floats) {
  if (floats == 0) floats = 1;
  return static_cast<float*>(::operator new(floats * sizeof(float), std::align_val_t(kAlign)));
}
void AlignedFree(float* p) {
  if (p != nullptr) ::operator delete(p, std::align_val_t(kAlign));
}

std::string LayerWeightName(std::string_view prefix, int l) {
  return std::string(prefix) + "layer" + std::to_string(l) + ".weight";
}
std::string LayerBiasName(std::string_view prefix, int l) {
  return std::string(prefix) + "layer" + std::to_string(l) + ".bias";
}

size_t WeightBytes(WeightKind kind) {
  return kind == WeightKind::kFloat32 ? 4 : kind == WeightKind::kBFloat16 ? 2 : 1;
}

}  // namespace

// ------------------------------------------------------------ weight kinds

std::string_view WeightKindName(WeightKind kind) {
  switch (kind) {
    case WeightKind::kFloat32: return "fp32";
    case WeightKind::kBFloat16: return "bf16";
    case WeightKind::kInt8: return "int8";
  }
  return "?";
}

Result<WeightKind> ParseWeightKind(std::string_view name, std::string_view what) {
  for (WeightKind k : kWeightKinds) {
    if (name == WeightKindName(k)) return k;
  }
  return Status::InvalidArgument(std::string(what) + ": expected fp32, bf16 or int8, got '" + std::string(name) + "'");
}

// ------------------------------------------------------------ SELU public

float Selu(float z) { return SeluScalar(z); }

void SeluInPlace(float* values, size_t count) {
  size_t i = 0;
  constexpr size_t W = Simd::kWidth;
  for (; i + W <= count; i += W) Simd::Store(values + i, Simd::Selu(Simd::Load(values + i)));
  for (; i < count; ++i) values[i] = SeluScalar(values[i]);
}

// ------------------------------------------------------------------ shape

int64_t MlpBankShape::EncoderParameterCount() const {
  int64_t n = 0;
  for (size_t l = 0; l + 1 < widths.size(); ++l) {
    n += static_cast<int64_t>(widths[l]) * widths[l + 1] + widths[l + 1];
  }
  return n;
}

int64_t MlpBankShape::ParameterCount() const {
  return static_cast<int64_t>(num_encoders) * EncoderParameterCount();
}

int64_t MlpBankShape::FlopsPerFrame() const {
  int64_t macs = 0;
  for (size_t l = 0; l + 1 < widths.size(); ++l) {
    macs += static_cast<int64_t>(widths[l]) * widths[l + 1];
  }
  return 2 * static_cast<int64_t>(num_encoders) * macs;
}

std::string MlpBankShape::ToString() const {
  std::string s = std::to_string(num_encoders) + " x [";
  for (size_t i = 0; i < widths.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(widths[i]);
  }
  return s + "]";
}

Status MlpBankShape::Validate() const {
  const std::string what = "MLP bank shape " + ToString();
  if (num_encoders < 1 || num_encoders > 65536) {
    return Status::InvalidArgument(what + ": encoder count must be in [1, 65536]");
  }
  if (widths.size() < 2 || widths.size() > 65) {
    return Status::InvalidArgument(what + ": needs between 2 and 65 widths (input .. output)");
  }
  int max_w = 0;
  for (int w : widths) {
    if (w < 1 || w > (1 << 20)) {
      return Status::InvalidArgument(what + ": every width must be in [1, 1048576]");
    }
    max_w = std::max(max_w, w);
  }
  if (static_cast<int64_t>(num_encoders) * max_w > (int64_t{1} << 30)) {
    return Status::InvalidArgument(what + ": encoder count x widest layer exceeds 2^30");
  }
  int64_t per = 0;
  for (size_t l = 0; l + 1 < widths.size(); ++l) {
    per += static_cast<int64_t>(widths[l]) * widths[l + 1] + widths[l + 1];
  }
  if (per * num_encoders > (int64_t{1} << 31)) {
    return Status::InvalidArgument(what + ": more than 2^31 parameters");
  }
  return Status::Ok();
}

// ------------------------------------------------------------- parameters

MlpBankParameters MlpBankParameters::Zeros(const MlpBankShape& shape) {
  MlpBankParameters p;
  p.shape = shape;
  const size_t e = static_cast<size_t>(shape.num_encoders);
  for (int l = 0; l < shape.num_layers(); ++l) {
    const size_t in = shape.widths[l], out = shape.widths[l + 1];
    p.weights.emplace_back(e * out * in, 0.0f);
    p.biases.emplace_back(e * out, 0.0f);
  }
  return p;
}

Status MlpBankParameters::Validate() const {
  MOCAPNET_RETURN_IF_ERROR(shape.Validate());
  const int L = shape.num_layers();
  if (static_cast<int>(weights.size()) != L || static_cast<int>(biases.size()) != L) {
    return Status::InvalidArgument("MLP bank parameters: " + std::to_string(weights.size()) +
                                   " weight and " + std::to_string(biases.size()) +
                                   " bias layers for a " + std::to_string(L) + "-layer shape " +
                                   shape.ToString());
  }
  const size_t E = static_cast<size_t>(shape.num_encoders);
  for (int l = 0; l < L; ++l) {
    const size_t in = shape.widths[l], out = shape.widths[l + 1];
    if (weights[l].size() != E * out * in || biases[l].size() != E * out) {
      return Status::InvalidArgument(
          "MLP bank parameters: layer " + std::to_string(l) + " has " +
          std::to_string(weights[l].size()) + " weights and " + std::to_string(biases[l].size()) +
          " biases, shape " + shape.ToString() + " needs " + std::to_string(E * out * in) +
          " and " + std::to_string(E * out));
    }
    for (size_t i = 0; i < weights[l].size(); ++i) {
      if (!std::isfinite(weights[l][i])) {
        const size_t e = i / (out * in), o = (i / in) % out, c = i % in;
        return Status::InvalidArgument(
            "MLP bank parameters: layer " + std::to_string(l) + " weight (encoder " +
            std::to_string(e) + ", row " + std::to_string(o) + ", col " + std::to_string(c) +
            ") is " + (std::isnan(weights[l][i]) ? "NaN" : "infinite"));
      }
    }
    for (size_t i = 0; i < biases[l].size(); ++i) {
      if (!std::isfinite(biases[l][i])) {
        return Status::InvalidArgument(
            "MLP bank parameters: layer " + std::to_string(l) + " bias (encoder " +
            std::to_string(i / out) + ", row " + std::to_string(i % out) + ") is " +
            (std::isnan(biases[l][i]) ? "NaN" : "infinite"));
      }
    }
  }
  return Status::Ok();
}

// ------------------------------------------------------------ packed bank

// Packed layout. Layer 0 of all encoders is one stacked matrix of
// rows0 = E*h1 rows, padded to rows0_pad (multiple of 16) and stored as
// rows0_pad/16 panels of K0 x 16 (k-major). Layer l >= 1 is stored per
// encoder: out_pad(l) = roundup(out_l, 16) rows, out_pad/16 panels of in_l x
// 16, encoder blocks back to back. The weights (elements of the bank's kind)
// live in `weights`; biases and row scales (1 unless int8), padded the same
// way, in `values`. Padding rows are zero.
struct MlpBank::Packed {
  struct Layer {
    int in = 0, out = 0, out_pad = 0;
    size_t w_offset = 0;          // weight elements into weights
    size_t b_offset = 0;          // floats into values
    size_t s_offset = 0;          // floats into values
    size_t w_encoder_stride = 0;  // weight elements between encoders (layers >= 1)
    size_t b_encoder_stride = 0;  // floats between encoders, biases and scales
  };
  WeightKind kind = WeightKind::kFloat32;
  std::vector<Layer> layers;
  int rows0 = 0, rows0_pad = 0;  // layer-0 stacked rows
  int group = 1;                 // encoders per layer-0 group in Forward
  int group_rows = 0;            // rows of the layer-0 group buffer
  int scratch_rows = 0;          // max out_pad over layers >= 1
  std::unique_ptr<float[], MlpBank::Workspace::Deleter> weights;  // raw storage of the kind's elements
  std::unique_ptr<float[], MlpBank::Workspace::Deleter> values;
  size_t weight_elements = 0, value_count = 0;

  template <typename T>
  const T* Weights(size_t offset) const { return reinterpret_cast<const T*>(weights.get()) + offset; }
  const float* Values(size_t offset) const { return values.get() + offset; }
};

void MlpBank::Workspace::Deleter::operator()(float* p) const { AlignedFree(p); }

MlpBank::MlpBank(MlpBankShape shape, std::unique_ptr<Packed> packed)
    : shape_(std::move(shape)), packed_(std::move(packed)) {}
MlpBank::MlpBank(MlpBank&&) noexcept = default;
MlpBank& MlpBank::operator=(MlpBank&&) noexcept = default;
MlpBank::~MlpBank() = default;

WeightKind MlpBank::weight_kind() const { return packed_->kind; }

size_t MlpBank::PackedBytes() const {
  return packed_->weight_elements * WeightBytes(packed_->kind) + packed_->value_count * sizeof(float);
}

namespace {

// float32 -> bfloat16 bits, round to nearest, ties to even (finite inputs).
uint16_t ToBFloat16(float w) {
  const uint32_t u = std::bit_cast<uint32_t>(w);
  return static_cast<uint16_t>((u + 0x7FFFu + ((u >> 16) & 1u)) >> 16);
}

// The documented int8 row scale (mlp_bank.h, NUMBERS).
float Int8Scale(const float* row, int K) {
  float m = 0.0f;
  for (int k = 0; k < K; ++k) m = std::max(m, std::abs(row[k]));
  const float s = m / 127.0f;
  return s > 0.0f ? s : 1.0f;
}
int8_t ToInt8(float w, float s) {
  return static_cast<int8_t>(std::clamp(std::nearbyint(w / s), -127.0f, 127.0f));
}

// Packs a row-major (rows x K) matrix into panels of the kind's elements at
// `dst`, its per-row scales into `scales` (1 unless int8). Returns the
// first row whose weights do not fit the kind (bf16 overflow), or -1.
template <typename T>
int PackPanels(const float* src, int rows, int K, T* dst, float* scales) {
  for (int r = 0; r < rows; ++r) {
    const int p = r / kPanel, pr = r % kPanel;
    T* panel = dst + static_cast<size_t>(p) * K * kPanel;
    const float* row = src + static_cast<size_t>(r) * K;
    float s = 1.0f;
    if constexpr (std::is_same_v<T, int8_t>) s = Int8Scale(row, K);
    scales[r] = s;
    for (int k = 0; k < K; ++k) {
      T& out = panel[static_cast<size_t>(k) * kPanel + pr];
      if constexpr (std::is_same_v<T, float>) {
        out = row[k];
      } else if constexpr (std::is_same_v<T, uint16_t>) {
        out = ToBFloat16(row[k]);
        if (!std::isfinite(std::bit_cast<float>(static_cast<uint32_t>(out) << 16))) return r;
      } else {
        out = ToInt8(row[k], s);
      }
    }
  }
  return -1;
}

// The weights of a packed matrix as float32 (int8: q * s), row-major.
template <typename T>
void UnpackPanels(const T* panels, const float* scales, int rows, int K, float* dst) {
  for (int r = 0; r < rows; ++r) {
    const T* panel = panels + static_cast<size_t>(r / kPanel) * K * kPanel;
    float* row = dst + static_cast<size_t>(r) * K;
    for (int k = 0; k < K; ++k) {
      const T v = panel[static_cast<size_t>(k) * kPanel + r % kPanel];
      if constexpr (std::is_same_v<T, float>) {
        row[k] = v;
      } else if constexpr (std::is_same_v<T, uint16_t>) {
        row[k] = std::bit_cast<float>(static_cast<uint32_t>(v) << 16);
      } else {
        row[k] = static_cast<float>(v) * scales[r];
      }
    }
  }
}

}  // namespace

template <typename T>
struct MlpBank::Kind {
  static Status Pack(const MlpBankParameters& params, Packed* pk);
  static void Unpack(const Packed& pk, MlpBankParameters* p);
  static void Forward(const MlpBank& bank, ConstMatrixView input, MatrixView output, Workspace* ws,
                      EncoderRange range);
};

Result<MlpBank> MlpBank::Create(const MlpBankParameters& params, WeightKind kind) {
  MOCAPNET_RETURN_IF_ERROR(params.Validate());
  const MlpBankShape& s = params.shape;
  const int E = s.num_encoders, L = s.num_layers();
  auto pk = std::make_unique<Packed>();
  pk->kind = kind;
  pk->rows0 = E * s.widths[1];
  pk->rows0_pad = RoundUp(pk->rows0, kPanel);
  // Offsets: weight blocks start on 64-byte boundaries in every kind.
  const size_t wmul = kAlign / WeightBytes(kind);
  size_t wtotal = 0, vtotal = 0;
  for (int l = 0; l < L; ++l) {
    Packed::Layer ly;
    ly.in = s.widths[l];
    ly.out = s.widths[l + 1];
    ly.out_pad = RoundUp(ly.out, kPanel);
    ly.w_offset = wtotal;
    ly.b_offset = vtotal;
    if (l == 0) {
      wtotal += static_cast<size_t>(pk->rows0_pad) * ly.in;
      vtotal += pk->rows0_pad;
    } else {
      ly.w_encoder_stride = static_cast<size_t>(ly.out_pad) * ly.in;
      ly.b_encoder_stride = ly.out_pad;
      wtotal += ly.w_encoder_stride * E;
      vtotal += ly.b_encoder_stride * E;
      pk->scratch_rows = std::max(pk->scratch_rows, ly.out_pad);
    }
    ly.s_offset = vtotal;
    vtotal += vtotal - ly.b_offset;  // the scales, laid out as the biases
    wtotal = (wtotal + wmul - 1) / wmul * wmul;
    vtotal = (vtotal + 15) / 16 * 16;
    pk->layers.push_back(ly);
  }
  if (L == 1) pk->scratch_rows = 0;
  // Layer-0 outputs of a group for a full chunk should fit in ~256 KiB.
  const size_t per_encoder = static_cast<size_t>(s.widths[1]) * kMaxFramesPerChunk * sizeof(float);
  pk->group = static_cast<int>(std::clamp<size_t>(kGroupBytes / per_encoder, 1, E));
  pk->group_rows = (std::min(pk->group * s.widths[1], pk->rows0) + kPanel - 1) / kPanel * kPanel + kPanel;
  pk->weight_elements = wtotal;
  pk->value_count = vtotal;
  const size_t wfloats = (wtotal * WeightBytes(kind) + sizeof(float) - 1) / sizeof(float);
  pk->weights.reset(AlignedAlloc(wfloats));
  std::memset(pk->weights.get(), 0, wfloats * sizeof(float));
  pk->values.reset(AlignedAlloc(vtotal));
  std::memset(pk->values.get(), 0, vtotal * sizeof(float));
  Status packed = kind == WeightKind::kFloat32    ? Kind<float>::Pack(params, pk.get())
                  : kind == WeightKind::kBFloat16 ? Kind<uint16_t>::Pack(params, pk.get())
                                                  : Kind<int8_t>::Pack(params, pk.get());
  MOCAPNET_RETURN_IF_ERROR(packed);
  return MlpBank(s, std::move(pk));
}

template <typename T>
Status MlpBank::Kind<T>::Pack(const MlpBankParameters& params, Packed* pk) {
  const int E = params.shape.num_encoders;
  T* w = reinterpret_cast<T*>(pk->weights.get());
  float* v = pk->values.get();
  for (int l = 0; l < params.shape.num_layers(); ++l) {
    const Packed::Layer& ly = pk->layers[l];
    const int encoders = l == 0 ? 1 : E;
    const int rows = l == 0 ? pk->rows0 : ly.out;
    for (int e = 0; e < encoders; ++e) {
      const size_t src = static_cast<size_t>(e) * rows;
      const int bad = PackPanels<T>(params.weights[l].data() + src * ly.in, rows, ly.in,
                                    w + ly.w_offset + e * ly.w_encoder_stride,
                                    v + ly.s_offset + e * ly.b_encoder_stride);
      if (bad >= 0) {
        const int row = l == 0 ? bad % ly.out : bad, enc = l == 0 ? bad / ly.out : e;
        return Status::InvalidArgument("MLP bank parameters: layer " + std::to_string(l) + " (encoder " +
                                       std::to_string(enc) + ", row " + std::to_string(row) +
                                       ") has a weight beyond the bfloat16 range");
      }
      std::memcpy(v + ly.b_offset + e * ly.b_encoder_stride, params.biases[l].data() + src,
                  rows * sizeof(float));
    }
  }
  return Status::Ok();
}

template <typename T>
void MlpBank::Kind<T>::Unpack(const Packed& pk, MlpBankParameters* p) {
  const int E = p->shape.num_encoders;
  for (int l = 0; l < p->shape.num_layers(); ++l) {
    const Packed::Layer& ly = pk.layers[l];
    const int encoders = l == 0 ? 1 : E;
    const int rows = l == 0 ? pk.rows0 : ly.out;
    for (int e = 0; e < encoders; ++e) {
      const size_t dst = static_cast<size_t>(e) * rows;
      UnpackPanels<T>(pk.Weights<T>(ly.w_offset + e * ly.w_encoder_stride),
                      pk.Values(ly.s_offset + e * ly.b_encoder_stride), rows, ly.in,
                      p->weights[l].data() + dst * ly.in);
      std::memcpy(p->biases[l].data() + dst, pk.Values(ly.b_offset + e * ly.b_encoder_stride),
                  rows * sizeof(float));
    }
  }
}

MlpBankParameters MlpBank::ExportParameters() const {
  MlpBankParameters p = MlpBankParameters::Zeros(shape_);
  switch (packed_->kind) {
    case WeightKind::kFloat32: Kind<float>::Unpack(*packed_, &p); break;
    case WeightKind::kBFloat16: Kind<uint16_t>::Unpack(*packed_, &p); break;
    case WeightKind::kInt8: Kind<int8_t>::Unpack(*packed_, &p); break;
  }
  return p;
}

// ------------------------------------------------------------ persistence

Status MlpBank::AppendTo(TensorFileWriter* writer, std::string_view prefix) const {
  if (writer == nullptr) return Status::InvalidArgument("MlpBank::AppendTo: null writer");
  const std::string p(prefix);
  const MlpBankParameters params = ExportParameters();
  const int32_t version = 1, e = shape_.num_encoders;
  std::vector<int32_t> widths(shape_.widths.begin(), shape_.widths.end());
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt32(p + "mlp_bank.version", {1}, {&version, 1}));
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt32(p + "mlp_bank.num_encoders", {1}, {&e, 1}));
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt32(p + "mlp_bank.widths",
                                            {static_cast<int64_t>(widths.size())}, widths));
  for (int l = 0; l < shape_.num_layers(); ++l) {
    const int64_t in = shape_.widths[l], out = shape_.widths[l + 1];
    MOCAPNET_RETURN_IF_ERROR(
        writer->AddFloat32(LayerWeightName(prefix, l), {e, out, in}, params.weights[l]));
    MOCAPNET_RETURN_IF_ERROR(writer->AddFloat32(LayerBiasName(prefix, l), {e, out}, params.biases[l]));
  }
  return Status::Ok();
}

Status MlpBank::Save(const std::string& path) const {
  TensorFileWriter writer;
  MOCAPNET_RETURN_IF_ERROR(AppendTo(&writer));
  return writer.WriteFile(path);
}

Result<MlpBank> MlpBank::FromTensorFile(const TensorFile& file, std::string_view prefix) {
  const std::string p(prefix);
  const std::string ctx = file.Context();
  Result<std::span<const int32_t>> version = file.Int32(p + "mlp_bank.version", {1});
  if (!version.ok()) return version.status();
  if ((*version)[0] != 1) {
    return Status::Corrupt(ctx + ": tensor '" + p + "mlp_bank.version': unsupported MLP bank version " +
                           std::to_string((*version)[0]) + " (this build reads 1)");
  }
  Result<std::span<const int32_t>> num = file.Int32(p + "mlp_bank.num_encoders", {1});
  if (!num.ok()) return num.status();
  Result<std::span<const int32_t>> widths = file.Int32(p + "mlp_bank.widths");
  if (!widths.ok()) return widths.status();
  MlpBankParameters params;
  params.shape.num_encoders = (*num)[0];
  params.shape.widths.assign(widths->begin(), widths->end());
  if (file.Find(p + "mlp_bank.widths")->dims.size() != 1) {
    return Status::Corrupt(ctx + ": tensor '" + p + "mlp_bank.widths' must have rank 1");
  }
  if (Status s = params.shape.Validate(); !s.ok()) {
    return Status::Corrupt(ctx + ": " + s.message());
  }
  const int L = params.shape.num_layers();
  const int64_t E = params.shape.num_encoders;
  if (file.Contains(LayerWeightName(prefix, L)) || file.Contains(LayerBiasName(prefix, L))) {
    return Status::Corrupt(ctx + ": tensor '" + LayerWeightName(prefix, L) +
                           "' exists but the declared shape " + params.shape.ToString() + " has " +
                           std::to_string(L) + " layers");
  }
  for (int l = 0; l < L; ++l) {
    const int64_t in = params.shape.widths[l], out = params.shape.widths[l + 1];
    const std::string wn = LayerWeightName(prefix, l), bn = LayerBiasName(prefix, l);
    Result<std::span<const float>> w = file.Float32(wn, {E, out, in});
    if (!w.ok()) return w.status().WithContext("bank " + params.shape.ToString());
    Result<std::span<const float>> b = file.Float32(bn, {E, out});
    if (!b.ok()) return b.status().WithContext("bank " + params.shape.ToString());
    for (size_t i = 0; i < w->size(); ++i) {
      if (!std::isfinite((*w)[i])) {
        return Status::Corrupt(ctx + ": tensor '" + wn + "': element " + std::to_string(i) +
                               " (encoder " + std::to_string(i / (out * in)) + ", row " +
                               std::to_string((i / in) % out) + ", col " + std::to_string(i % in) +
                               ") is not finite");
      }
    }
    for (size_t i = 0; i < b->size(); ++i) {
      if (!std::isfinite((*b)[i])) {
        return Status::Corrupt(ctx + ": tensor '" + bn + "': element " + std::to_string(i) +
                               " (encoder " + std::to_string(i / out) + ", row " +
                               std::to_string(i % out) + ") is not finite");
      }
    }
    params.weights.emplace_back(w->begin(), w->end());
    params.biases.emplace_back(b->begin(), b->end());
  }
  Result<MlpBank> bank = Create(params);
  if (!bank.ok()) return Status::Corrupt(ctx + ": " + bank.status().message());
  return bank;
}

Result<MlpBank> MlpBank::Load(const std::string& path, std::string_view prefix) {
  Result<TensorFile> file = TensorFile::ReadFile(path);
  if (!file.ok()) return file.status();
  return FromTensorFile(*file, prefix);
}

Result<MlpBank> MlpBank::Load(const std::string& path, const MlpBankShape& expected,
                              std::string_view prefix) {
  Result<MlpBank> bank = Load(path, prefix);
  if (!bank.ok()) return bank;
  if (!(bank->shape() == expected)) {
    return Status::InvalidArgument("tensor file '" + path + "': bank '" + std::string(prefix) +
                                   "' has shape " + bank->shape().ToString() + ", expected " +
                                   expected.ToString());
  }
  return bank;
}

// -------------------------------------------------------------- workspace

MlpBank::Workspace::Workspace() = default;
MlpBank::Workspace::~Workspace() = default;
MlpBank::Workspace::Workspace(Workspace&&) noexcept = default;
MlpBank::Workspace& MlpBank::Workspace::operator=(Workspace&&) noexcept = default;

float* MlpBank::Workspace::Ensure(size_t floats) {
  if (floats > capacity_) {
    buffer_.reset();
    buffer_.reset(AlignedAlloc(floats));
    capacity_ = floats;
  }
  return buffer_.get();
}

namespace {
// Layer-0 group buffer + two ping-pong scratch buffers, each `chunk` columns.
size_t WorkspaceFloats(int group_rows, int scratch_rows, int chunk) {
  return static_cast<size_t>(chunk) * (static_cast<size_t>(group_rows) + 2 * scratch_rows);
}
}  // namespace

size_t MlpBank::Workspace::BytesFor(const MlpBank& bank, int frames) {
  const int chunk = std::clamp(frames, 1, kMaxFramesPerChunk);
  return WorkspaceFloats(bank.packed_->group_rows, bank.packed_->scratch_rows, chunk) * sizeof(float);
}

void MlpBank::Workspace::Reserve(const MlpBank& bank, int max_frames) {
  Ensure(BytesFor(bank, max_frames) / sizeof(float));
}

// ---------------------------------------------------------------- forward

Status MlpBank::Forward(ConstMatrixView input, MatrixView output, Workspace* ws) const {
  return Forward(input, output, ws, EncoderRange{0, shape_.num_encoders});
}

Status MlpBank::ForwardFrame(std::span<const float> input, std::span<float> output,
                             Workspace* ws) const {
  if (input.size() != static_cast<size_t>(shape_.input_size()) ||
      output.size() != static_cast<size_t>(shape_.total_output_size())) {
    return Status::InvalidArgument("MlpBank::ForwardFrame: bank " + shape_.ToString() +
                                   " needs " + std::to_string(shape_.input_size()) + " inputs and " +
                                   std::to_string(shape_.total_output_size()) + " outputs, got " +
                                   std::to_string(input.size()) + " and " +
                                   std::to_string(output.size()));
  }
  return Forward(ConstMatrixView{input.data(), shape_.input_size(), 1},
                 MatrixView{output.data(), shape_.total_output_size(), 1}, ws);
}

Status MlpBank::Forward(ConstMatrixView input, MatrixView output, Workspace* ws,
                        EncoderRange range) const {
  const int E = shape_.num_encoders;
  const int d_in = shape_.input_size();
  const int out_rows = shape_.total_output_size();
  if (ws == nullptr) return Status::InvalidArgument("MlpBank::Forward: null workspace");
  if (input.rows != d_in || output.rows != out_rows || input.cols != output.cols ||
      input.cols < 0) {
    return Status::InvalidArgument(
        "MlpBank::Forward: bank " + shape_.ToString() + " maps " + std::to_string(d_in) + " x N to " +
        std::to_string(out_rows) + " x N, got input " + std::to_string(input.rows) + " x " +
        std::to_string(input.cols) + " and output " + std::to_string(output.rows) + " x " +
        std::to_string(output.cols));
  }
  if (range.first < 0 || range.count < 0 || range.first > E || range.count > E - range.first) {
    return Status::InvalidArgument("MlpBank::Forward: encoder range [" + std::to_string(range.first) +
                                   ", +" + std::to_string(range.count) + ") outside [0, " +
                                   std::to_string(E) + ")");
  }
  if (input.cols == 0 || range.count == 0) return Status::Ok();
  if (input.data == nullptr || output.data == nullptr) {
    return Status::InvalidArgument("MlpBank::Forward: null input or output data");
  }

  switch (packed_->kind) {
    case WeightKind::kFloat32: Kind<float>::Forward(*this, input, output, ws, range); break;
    case WeightKind::kBFloat16: Kind<uint16_t>::Forward(*this, input, output, ws, range); break;
    case WeightKind::kInt8: Kind<int8_t>::Forward(*this, input, output, ws, range); break;
  }
  return Status::Ok();
}

// Forward of validated, non-empty arguments.
template <typename T>
void MlpBank::Kind<T>::Forward(const MlpBank& bank, ConstMatrixView input, MatrixView output, Workspace* ws,
                               EncoderRange range) {
  const MlpBankShape& shape = bank.shape_;
  const int L = shape.num_layers();
  const int d_in = shape.input_size(), d_out = shape.output_size();
  const int out_rows = shape.total_output_size();
  const int N = input.cols;
  const Packed& pk = *bank.packed_;
  const int chunk = std::min(N, kMaxFramesPerChunk);
  float* buf = ws->Ensure(WorkspaceFloats(pk.group_rows, pk.scratch_rows, chunk));
  float* l0 = buf;
  float* s0 = l0 + static_cast<size_t>(pk.group_rows) * chunk;
  float* s1 = s0 + static_cast<size_t>(pk.scratch_rows) * chunk;
  const size_t lds = pk.scratch_rows;

  const Packed::Layer& first = pk.layers[0];
  const int h1 = first.out;
  const size_t panel0 = static_cast<size_t>(first.in) * kPanel;

  for (int c0 = 0; c0 < N; c0 += chunk) {
    const int nc = std::min(chunk, N - c0);
    const float* x = input.data + static_cast<size_t>(c0) * d_in;
    // Encoders go in groups whose layer-0 outputs for the chunk stay in L2:
    // the group's rows of the stacked first layer (whole panels, so a panel
    // shared with a neighbouring group is computed by both, identically),
    // then the remaining layers encoder by encoder.
    for (int g0 = range.first; g0 < range.first + range.count; g0 += pk.group) {
      const int g1 = std::min(g0 + pk.group, range.first + range.count);
      const int p_begin = g0 * h1 / kPanel, p_end = (g1 * h1 + kPanel - 1) / kPanel;
      const size_t ld0 = static_cast<size_t>(p_end - p_begin) * kPanel;
      PanelGemm(pk.Weights<T>(first.w_offset + p_begin * panel0), p_end - p_begin, first.in,
                pk.Values(first.b_offset + p_begin * kPanel), pk.Values(first.s_offset + p_begin * kPanel),
                x, d_in, nc, l0, ld0, /*selu=*/L > 1);
      for (int e = g0; e < g1; ++e) {
        const float* in = l0 + (static_cast<size_t>(e) * h1 - static_cast<size_t>(p_begin) * kPanel);
        size_t ldi = ld0;
        for (int l = 1; l < L; ++l) {
          const Packed::Layer& ly = pk.layers[l];
          float* out = (l % 2 == 1) ? s0 : s1;
          PanelGemm(pk.Weights<T>(ly.w_offset + e * ly.w_encoder_stride), ly.out_pad / kPanel, ly.in,
                    pk.Values(ly.b_offset + e * ly.b_encoder_stride),
                    pk.Values(ly.s_offset + e * ly.b_encoder_stride), in, ldi, nc, out, lds,
                    /*selu=*/l < L - 1);
          in = out;
          ldi = lds;
        }
        float* y = output.data + static_cast<size_t>(c0) * out_rows + static_cast<size_t>(e) * d_out;
        for (int j = 0; j < nc; ++j) {
          std::memcpy(y + static_cast<size_t>(j) * out_rows, in + j * ldi, d_out * sizeof(float));
        }
      }
    }
  }
}

}  // namespace mocapnet
