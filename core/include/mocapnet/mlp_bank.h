// MlpBank: a bank of E small, independent self-normalizing MLP encoders that
// all read the same input vector (the MocapNET "ensemble of SNN encoders").
//
// SHAPE. Every encoder of a bank has the same layer widths
//   widths = [D_in, h1, ..., hK, D_out]
// i.e. K hidden layers with SELU activation followed by a linear output layer
// (K = 3 is the paper's "4-stage" encoder, K = 2 its "3-stage" one; K = 0 is
// a plain linear map). Widths are chosen by the caller (the caller owns the
// lambda formula); the bank only validates them.
//
//   SELU(z) = kSeluLambda * z                        for z > 0
//           = kSeluLambda * kSeluAlpha * (e^z - 1)   for z <= 0
//
// NUMBERS. Biases and all arithmetic are IEEE float32; the weights are held
// in one of three kinds (WeightKind), chosen at Create from float32
// parameters (files always hold float32):
//   fp32  as given; Save -> Load is bit-exact.
//   bf16  each weight rounded to bfloat16 (nearest, ties to even; 2 bytes),
//         widened back to float32 exactly inside the kernel.
//   int8  each row r (one output unit of one encoder) as q[r][k] in
//         [-127, 127] and a float32 scale s[r]: s = max_k |w[r][k]| / 127
//         (1 for an all-zero row), q = round-to-nearest-even(w / s)
//         (1 byte per weight + 4 per row).
// The lighter kinds read 1/2 and 1/4 of the weight bytes, which is what
// bounds one frame. Activations stay float32 in every kind.
//
// LAYOUTS (all matrices column-major, one column per frame, no padding):
//   input   D_in x N             frame j at input.data + j * D_in
//   output  (E * D_out) x N      encoder e's outputs for frame j at
//                                output.data + j * E * D_out + e * D_out
//   parameters (MlpBankParameters, also the on-disk layout):
//     weights[l]  E x out_l x in_l, row-major: encoder e, output unit o,
//                 input unit i at ((e * out_l) + o) * in_l + i
//     biases[l]   E x out_l, row-major
//   where in_l = widths[l], out_l = widths[l + 1]. Stacked over encoders,
//   weights[0] is one (E * h1) x D_in row-major matrix.
//
// COMPUTATION. The first layers of all encoders form one stacked
// (E*h1) x D_in matrix, packed once at load; Forward multiplies it by the
// D_in x N input in row blocks of a few encoders (so a block's outputs are
// still in L2 when that block's encoders run their remaining layers), then
// evaluates layers 1..K encoder by encoder. All products use one
// register-blocked float32 FMA kernel over weights re-packed at load time
// into 16-row panels (AVX-512, AVX2+FMA or portable scalar code, chosen at
// compile time; 4 panels x 6 frames per register tile on AVX-512); bf16 and
// int8 weights are widened to float32 in registers (exact), so every kind
// uses the same FMAs. Every output element is computed as
//   fp32, bf16:  acc = bias; for k = 0 .. in-1: acc = fma(w[k], x[k], acc);
//                act(acc)
//   int8:        acc = 0;    for k = 0 .. in-1: acc = fma(q[k], x[k], acc);
//                act(fma(acc, s, bias))
// in exactly that order, and SELU uses a fixed polynomial (not libm), so:
//   * results are BITWISE reproducible for each kind: an output column
//     depends only on the input column, the weights and the kind -- not on N,
//     on how frames are grouped into calls, on the encoder range, on the
//     thread, or on the SIMD width the library was compiled for (AVX-512 ==
//     AVX2 == scalar, the portable fallback where those instructions are
//     missing). Forward on N frames and ForwardFrame on each of them give
//     identical bits.
//   * this requires IEEE float semantics: do not compile this library with
//     -ffast-math (core/nn.cmake builds it with -ffp-contract=off).
// Accuracy vs an exact (double) evaluation of the fp32 bank is ordinary
// float32 rounding (relative error ~1e-6 for these sizes); SELU is within
// 2 ulp of exact. bf16 and int8 add their weight rounding (relative 2^-9 per
// weight, resp. half a step of max|row| / 127): what that costs a model is
// measured, not bounded here (models/README.md, "Lighter weights").
//
// MEMORY. A bank holds its weights once, packed (4, 2 or 1 bytes per weight
// by kind, plus zero padding of each per-encoder layer >= 1 to a multiple of
// 16 rows); the plain layout is rebuilt on demand by ExportParameters / Save
// (for bf16 and int8: the weights the bank computes with, widened to float32;
// int8 as q * s rounded to float32).
// Forward performs no heap allocation once the Workspace has grown to
// the largest batch it has seen (or was Reserve()d): the MlpBank is immutable
// after creation, and all scratch lives in the caller's Workspace. Frames are
// processed in internal chunks of at most kMaxFramesPerChunk columns, so a
// Workspace never exceeds Workspace::BytesFor(bank, kMaxFramesPerChunk).
//
// THREAD SAFETY. An MlpBank is immutable after Create/Load: any number of
// threads may call its const methods (Forward, ForwardFrame, Save, ...)
// concurrently on one shared instance (e.g. held in a
// std::shared_ptr<const MlpBank>), each with its OWN Workspace. A Workspace is
// not thread-safe; use one per thread (it may be reused across banks and
// calls). Forward is single-threaded; to spread one batch over several
// threads, give each thread a disjoint EncoderRange (and its own Workspace)
// and let them write into the same output matrix: each call writes only the
// output rows of its own encoders.
//
// ERRORS. Methods return Status / Result (see status.h); nothing throws
// across this API except std::bad_alloc when memory runs out.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mocapnet/status.h"
#include "mocapnet/tensor_file.h"

namespace mocapnet {

inline constexpr float kSeluLambda = 1.0507009873554805f;
inline constexpr float kSeluAlpha = 1.6732632423543772f;

// SELU of one value, bit-identical to what MlpBank and the trainer apply.
// NaN propagates; -inf maps to -kSeluLambda*kSeluAlpha.
float Selu(float z);
// SELU applied in place to `count` contiguous values (vectorised; the same
// bits as Selu() element by element).
void SeluInPlace(float* values, size_t count);

// How an MlpBank holds its weights (see NUMBERS above).
enum class WeightKind { kFloat32, kBFloat16, kInt8 };
inline constexpr WeightKind kWeightKinds[] = {WeightKind::kFloat32, WeightKind::kBFloat16, WeightKind::kInt8};
// "fp32", "bf16", "int8": the names flags and logs use.
std::string_view WeightKindName(WeightKind kind);
// The kind named `name`; InvalidArgument naming `what` (e.g. "--weights")
// and the value otherwise.
Result<WeightKind> ParseWeightKind(std::string_view name, std::string_view what);
// The weights the server and the tools load into the shipped models unless told otherwise
// (--weights): the fastest kind whose MPJPE-PA on the validation split stays
// within 0.3 mm of fp32 (models/README.md, "Lighter weights").
inline constexpr WeightKind kServingWeights = WeightKind::kInt8;

// The widths and encoder count of a bank.
struct MlpBankShape {
  int num_encoders = 0;     // E >= 1
  std::vector<int> widths;  // [D_in, h1, ..., hK, D_out], size >= 2, all >= 1

  int input_size() const { return widths.front(); }
  int output_size() const { return widths.back(); }  // per encoder (D_out)
  int total_output_size() const { return num_encoders * widths.back(); }  // E * D_out
  int num_layers() const { return static_cast<int>(widths.size()) - 1; }  // weight layers
  int num_hidden_layers() const { return num_layers() - 1; }

  // Weights + biases of one encoder: sum_l (in_l * out_l + out_l).
  int64_t EncoderParameterCount() const;
  // E * EncoderParameterCount().
  int64_t ParameterCount() const;
  // Nominal FLOPs to evaluate one frame through all encoders: 2 * the number
  // of weight multiply-adds = 2 * E * sum_l in_l * out_l (bias additions and
  // activations not counted). This is the number benchmarks divide by time.
  int64_t FlopsPerFrame() const;

  // InvalidArgument unless 1 <= E <= 65536, 2 <= widths.size() <= 65,
  // 1 <= each width <= 1048576, E * max(width) <= 2^30 and the bank has at
  // most 2^31 parameters.
  Status Validate() const;
  // "51 x [749, 220, 220, 220, 2]".
  std::string ToString() const;

  bool operator==(const MlpBankShape&) const = default;
};

// Plain parameters of a bank in the documented row-major layout (above).
struct MlpBankParameters {
  MlpBankShape shape;
  std::vector<std::vector<float>> weights;  // [layer]: E * out_l * in_l
  std::vector<std::vector<float>> biases;   // [layer]: E * out_l

  // All-zero parameters of the right sizes (shape must be valid).
  static MlpBankParameters Zeros(const MlpBankShape& shape);
  // Index of weight (layer, encoder, out, in) in weights[layer].
  size_t WeightIndex(int layer, int encoder, int out, int in) const {
    const size_t o = static_cast<size_t>(shape.widths[layer + 1]);
    const size_t i = static_cast<size_t>(shape.widths[layer]);
    return (static_cast<size_t>(encoder) * o + static_cast<size_t>(out)) * i +
           static_cast<size_t>(in);
  }
  // Shape valid, vector sizes match it, every value finite. Messages name
  // the layer, encoder, row and column of the first offending value.
  Status Validate() const;
};

// Non-owning views of contiguous column-major float matrices.
struct ConstMatrixView {
  const float* data = nullptr;
  int rows = 0;
  int cols = 0;
};
struct MatrixView {
  float* data = nullptr;
  int rows = 0;
  int cols = 0;
};

// Encoders [first, first + count) of a bank.
struct EncoderRange {
  int first = 0;
  int count = 0;
};

class MlpBank {
 public:
  // Frames are processed in chunks of at most this many columns.
  static constexpr int kMaxFramesPerChunk = 128;

  class Workspace;

  // Validates `params` (sizes, finiteness) and builds the bank, holding the
  // weights as `kind` (InvalidArgument if a weight overflows bfloat16).
  static Result<MlpBank> Create(const MlpBankParameters& params,
                                WeightKind kind = WeightKind::kFloat32);

  // TENSORS of a bank inside a tensor file, with an optional name prefix so
  // one file can hold several banks (e.g. prefix "hip/" and "angles/"):
  //   <prefix>mlp_bank.version       int32   [1]  = 1 (this layout)
  //   <prefix>mlp_bank.num_encoders  int32   [1]  = E
  //   <prefix>mlp_bank.widths        int32   [K+2]
  //   <prefix>layer<l>.weight        float32 [E, out_l, in_l]   l = 0..K
  //   <prefix>layer<l>.bias          float32 [E, out_l]
  // FromTensorFile checks the version, that the widths form a valid shape,
  // that every layer tensor has exactly the dims the widths imply, that no
  // layer<K+1>.weight exists, and that every value is finite; failures are
  // Corrupt and name the file and tensor. Other tensors are ignored.
  static Result<MlpBank> FromTensorFile(const TensorFile& file, std::string_view prefix = "");
  // Reads `path` (a tensor file) and calls FromTensorFile.
  static Result<MlpBank> Load(const std::string& path, std::string_view prefix = "");
  // As Load, and additionally fails with InvalidArgument unless the stored
  // shape equals `expected` (e.g. what a model manifest declares).
  static Result<MlpBank> Load(const std::string& path, const MlpBankShape& expected,
                              std::string_view prefix = "");

  // Adds this bank's tensors (named as above) to `writer`.
  Status AppendTo(TensorFileWriter* writer, std::string_view prefix = "") const;
  // Writes a tensor file holding only this bank (no prefix), atomically.
  Status Save(const std::string& path) const;

  // The parameters, unpacked to the documented layout (bit-exact copy).
  MlpBankParameters ExportParameters() const;

  const MlpBankShape& shape() const { return shape_; }
  WeightKind weight_kind() const;
  // Bytes of packed weights, biases and scales Forward reads per frame when
  // every encoder runs (one frame reads all of them once).
  size_t PackedBytes() const;

  // Batched inference: input is D_in x N, output is (E*D_out) x N (see
  // LAYOUTS); N = input.cols = output.cols may be 0. input and output must
  // not overlap. Returns InvalidArgument (and writes nothing) if the dims do
  // not match the shape, a pointer is null with N > 0, or ws is null.
  Status Forward(ConstMatrixView input, MatrixView output, Workspace* ws) const;
  // Computes only encoders [range.first, range.first + range.count) and
  // writes only their rows of `output` (which still has E*D_out rows); other
  // rows are left untouched. The values are identical to a full Forward.
  Status Forward(ConstMatrixView input, MatrixView output, Workspace* ws,
                 EncoderRange range) const;
  // One frame: input.size() == D_in, output.size() == E*D_out. Identical
  // bits to Forward on a batch containing this frame.
  Status ForwardFrame(std::span<const float> input, std::span<float> output,
                      Workspace* ws) const;

  MlpBank(MlpBank&&) noexcept;
  MlpBank& operator=(MlpBank&&) noexcept;
  ~MlpBank();
  MlpBank(const MlpBank&) = delete;
  MlpBank& operator=(const MlpBank&) = delete;

 private:
  struct Packed;
  template <typename T>
  struct Kind;  // packing and forward of one weight element type (mlp_bank.cpp)
  MlpBank(MlpBankShape shape, std::unique_ptr<Packed> packed);
  MlpBankShape shape_;
  std::unique_ptr<Packed> packed_;
};

// Per-thread scratch for MlpBank::Forward. Default-constructed empty; grows
// (one allocation) the first time a call needs more room and never shrinks.
// Not thread-safe: one Workspace per thread. Movable, not copyable.
class MlpBank::Workspace {
 public:
  Workspace();
  ~Workspace();
  Workspace(Workspace&&) noexcept;
  Workspace& operator=(Workspace&&) noexcept;
  Workspace(const Workspace&) = delete;
  Workspace& operator=(const Workspace&) = delete;

  // Grows now so that Forward on `bank` with up to `max_frames` frames per
  // call will not allocate (max_frames above kMaxFramesPerChunk needs no more
  // room than kMaxFramesPerChunk).
  void Reserve(const MlpBank& bank, int max_frames);
  // Bytes a Workspace needs for `bank` and `frames` frames per call.
  static size_t BytesFor(const MlpBank& bank, int frames);
  // Bytes currently held.
  size_t capacity_bytes() const { return capacity_ * sizeof(float); }

 private:
  friend class MlpBank;
  float* Ensure(size_t floats);  // grows if needed, returns 64-byte aligned
  struct Deleter {
    void operator()(float* p) const;
  };
  std::unique_ptr<float[], Deleter> buffer_;
  size_t capacity_ = 0;  // floats
};

}  // namespace mocapnet
