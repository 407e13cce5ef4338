// Tensor files: a small, versioned, checksummed container of named tensors.
//
// MlpBank weights, trainer checkpoints and anything else that is "a few named
// arrays of numbers" are stored in this format. A file is written in one go
// (TensorFileWriter) and read in one go (TensorFile): the reader loads the
// whole file, validates every byte, and only then hands out read-only views.
//
// FILE FORMAT, version 1 (all integers little-endian, no implicit padding):
//
//   offset  size  field
//   0       8     magic, the ASCII bytes "MNTENSOR"
//   8       4     uint32 format version (= kTensorFileVersion = 1)
//   12      4     uint32 tensor count T
//   16      8     uint64 header size H: bytes from offset 0 to the end of the
//                 tensor table (the header checksum follows at offset H)
//   24      8     uint64 total file size in bytes
//   32      ...   tensor table, T entries back to back, each:
//                   uint16 name length L (1..65535)
//                   L bytes name (any bytes; names are unique in a file)
//                   uint32 dtype (1 = float32, 2 = int32, 3 = int64,
//                                 4 = float16)
//                   uint32 rank R (0..kMaxTensorRank; rank 0 is a scalar)
//                   R x uint32 dims, outermost first (row-major / C order)
//                   uint64 data offset (from file start; multiple of 64)
//                   uint64 data size in bytes (= product(dims) * dtype size)
//                   uint32 CRC-32C of the data bytes
//   H       4     uint32 CRC-32C of bytes [0, H) (magic .. end of table)
//   H+4     ...   data: each tensor's bytes at its offset, in table order,
//                 tensors not overlapping; every byte between the end of one
//                 region and the start of the next (and before the first) is
//                 zero. The file ends exactly at the end of the last tensor
//                 (or at H+4 when there are no tensors).
//
// Element data is stored row-major (last dim fastest), little-endian, IEEE-754
// binary32 for float32 (bit patterns are kept as is: save -> load is
// bit-exact, NaN payloads included; the container never judges values).
// CRC-32C is the Castagnoli polynomial (0x1EDC6F41, reflected 0x82F63B78),
// as used by iSCSI/ext4/leveldb; Crc32c("123456789") == 0xE3069283.
//
// Validation on read (everything is checked before any view is returned):
// file size vs the recorded size (truncation or trailing bytes), magic,
// version, header bounds, header checksum, every table entry (name length,
// uniqueness, dtype, rank, size == product(dims) * element size without
// overflow, offset alignment, bounds within the file, ordering), zero padding,
// and every tensor's data checksum. Any failure returns Status::Corrupt whose
// message names the source file and, where relevant, the tensor, e.g.
//   "tensor file 'm.mnt': tensor 'layer0.weight': data checksum mismatch".
// A missing file is NotFound; an OS read/write failure is IoError. Flipping
// any single byte of a valid file, or truncating it anywhere, is detected.
//
// The format requires a little-endian host (checked at compile time).
//
// Thread safety: a TensorFile is immutable after Read/Parse; its const
// methods and the views they return may be used from any number of threads.
// TensorFileWriter is a plain value: one thread at a time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mocapnet/status.h"

namespace mocapnet {

inline constexpr uint32_t kTensorFileVersion = 1;
inline constexpr int kMaxTensorRank = 8;
inline constexpr char kTensorFileMagic[8] = {'M', 'N', 'T', 'E', 'N', 'S', 'O', 'R'};

enum class DType : uint32_t {
  kFloat32 = 1,
  kInt32 = 2,
  kInt64 = 3,
  kFloat16 = 4,  // IEEE-754 binary16; written from and read back as float32
};

// "float32", "int32", "int64", "float16" (or "dtype(<n>)" for an unknown value).
std::string DTypeName(DType dtype);
// Bytes per element (4, 4, 8, 2), or 0 for an unknown dtype.
size_t DTypeSize(DType dtype);

// CRC-32C (Castagnoli) of `size` bytes, continuing from `crc` (pass 0 to
// start). Uses the SSE4.2 instruction when the build targets it, a table
// otherwise; both give the same value.
uint32_t Crc32c(const void* data, size_t size, uint32_t crc = 0);
// The table implementation, exposed so tests can check the two agree.
uint32_t Crc32cPortable(const void* data, size_t size, uint32_t crc = 0);

// IEEE-754 binary16 conversions (round to nearest even; no range check).
uint16_t FloatToHalf(float value);
float HalfToFloat(uint16_t half);

// Description of one stored tensor.
struct TensorInfo {
  std::string name;
  DType dtype = DType::kFloat32;
  std::vector<int64_t> dims;  // outermost first; empty for a scalar
  int64_t num_elements = 0;   // product of dims (1 for a scalar)
};

// "[51, 220, 749]".
std::string FormatDims(std::span<const int64_t> dims);

// Collects tensors (copying their data) and writes them as one file.
class TensorFileWriter {
 public:
  // Adds a tensor. Fails with InvalidArgument if the name is empty, longer
  // than 65535 bytes or already present, if the rank exceeds kMaxTensorRank,
  // if a dim is negative or > UINT32_MAX, or if data.size() differs from the
  // product of dims. Tensors are written in the order they were added.
  Status AddFloat32(std::string_view name, std::span<const int64_t> dims,
                    std::span<const float> data);
  Status AddInt32(std::string_view name, std::span<const int64_t> dims,
                  std::span<const int32_t> data);
  Status AddInt64(std::string_view name, std::span<const int64_t> dims,
                  std::span<const int64_t> data);
  // Convenience overloads for brace-initialised dims: AddFloat32("w", {2, 3}, d).
  Status AddFloat32(std::string_view name, std::initializer_list<int64_t> dims,
                    std::span<const float> data) {
    return AddFloat32(name, std::span<const int64_t>(dims.begin(), dims.size()), data);
  }
  Status AddInt32(std::string_view name, std::initializer_list<int64_t> dims,
                  std::span<const int32_t> data) {
    return AddInt32(name, std::span<const int64_t>(dims.begin(), dims.size()), data);
  }
  Status AddInt64(std::string_view name, std::initializer_list<int64_t> dims,
                  std::span<const int64_t> data) {
    return AddInt64(name, std::span<const int64_t>(dims.begin(), dims.size()), data);
  }

  // Stores float32 values as float16 (round to nearest even). Fails with
  // InvalidArgument, naming the tensor, for a non-finite value or one beyond
  // float16's range (|v| > 65504).
  Status AddFloat16(std::string_view name, std::initializer_list<int64_t> dims,
                    std::span<const float> data);

  bool Contains(std::string_view name) const;
  size_t tensor_count() const { return entries_.size(); }

  // The complete file image.
  std::string Serialize() const;
  // Writes Serialize() to `path` through a temporary file in the same
  // directory that is renamed into place, so readers never see a half file.
  Status WriteFile(const std::string& path) const;

 private:
  struct Entry {
    std::string name;
    DType dtype;
    std::vector<int64_t> dims;
    std::string bytes;  // little-endian element data
  };
  Status Add(std::string_view name, DType dtype, std::span<const int64_t> dims,
             const void* data, size_t count);
  std::vector<Entry> entries_;
};

// A fully validated, read-only tensor file held in memory.
class TensorFile {
 public:
  // Reads and validates `path`.
  static Result<TensorFile> ReadFile(const std::string& path);
  // Validates an in-memory file image; `source` names it in messages.
  static Result<TensorFile> Parse(std::string_view bytes, const std::string& source);

  TensorFile(TensorFile&&) = default;
  TensorFile& operator=(TensorFile&&) = default;

  const std::string& source() const { return source_; }
  const std::vector<TensorInfo>& tensors() const { return infos_; }
  // nullptr if absent.
  const TensorInfo* Find(std::string_view name) const;
  bool Contains(std::string_view name) const { return Find(name) != nullptr; }

  // Typed views of a tensor's elements (row-major), valid while this
  // TensorFile lives (moving the TensorFile keeps them valid). Fail with
  // NotFound if absent and Corrupt if the dtype differs. The overloads with
  // `expected_dims` also fail with Corrupt unless the dims match exactly.
  // Messages read "tensor file '<source>': tensor '<name>': ...".
  Result<std::span<const float>> Float32(std::string_view name) const;
  Result<std::span<const float>> Float32(std::string_view name,
                                         std::span<const int64_t> expected_dims) const;
  Result<std::span<const int32_t>> Int32(std::string_view name) const;
  Result<std::span<const int32_t>> Int32(std::string_view name,
                                         std::span<const int64_t> expected_dims) const;
  Result<std::span<const int64_t>> Int64(std::string_view name) const;
  Result<std::span<const int64_t>> Int64(std::string_view name,
                                         std::span<const int64_t> expected_dims) const;
  // A float16 tensor widened to float32 (a copy), with dims checked.
  Result<std::vector<float>> Float16(std::string_view name,
                                     std::initializer_list<int64_t> expected_dims) const;
  Result<std::span<const float>> Float32(std::string_view name,
                                         std::initializer_list<int64_t> expected_dims) const {
    return Float32(name, std::span<const int64_t>(expected_dims.begin(), expected_dims.size()));
  }
  Result<std::span<const int32_t>> Int32(std::string_view name,
                                         std::initializer_list<int64_t> expected_dims) const {
    return Int32(name, std::span<const int64_t>(expected_dims.begin(), expected_dims.size()));
  }
  Result<std::span<const int64_t>> Int64(std::string_view name,
                                         std::initializer_list<int64_t> expected_dims) const {
    return Int64(name, std::span<const int64_t>(expected_dims.begin(), expected_dims.size()));
  }

  // "tensor file '<source>'", the prefix of every message about this file.
  std::string Context() const;

 private:
  TensorFile() = default;
  Result<const void*> Typed(std::string_view name, DType dtype,
                            const std::span<const int64_t>* expected_dims) const;

  std::string source_;
  std::unique_ptr<std::byte[]> bytes_;  // the whole file
  size_t size_ = 0;
  std::vector<TensorInfo> infos_;
  std::vector<uint64_t> offsets_;  // data offset per tensor, parallel to infos_
};

}  // namespace mocapnet
