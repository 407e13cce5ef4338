#include "mocapnet/tensor_file.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <unordered_set>

#include <unistd.h>

#if defined(__SSE4_2__)
#include <nmmintrin.h>
#endif

namespace mocapnet {

static_assert(std::endian::native == std::endian::little,
              "the tensor file format (and this reader) assume a little-endian host");

namespace {

constexpr size_t kFixedHeaderSize = 32;
constexpr size_t kDataAlignment = 64;
// uint16 name length + 1 name byte + dtype + rank + offset + size + crc.
constexpr size_t kMinEntrySize = 2 + 1 + 4 + 4 + 8 + 8 + 4;

// ---------------------------------------------------------------- CRC-32C

constexpr uint32_t kCrc32cPoly = 0x82F63B78u;  // reflected Castagnoli

constexpr std::array<std::array<uint32_t, 256>, 8> MakeCrcTables() {
  std::array<std::array<uint32_t, 256>, 8> t{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ kCrc32cPoly : c >> 1;
    t[0][i] = c;
  }
  for (uint32_t i = 0; i < 256; ++i) {
    for (int s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFF];
  }
  return t;
}
constexpr auto kCrcTables = MakeCrcTables();

uint64_t AlignUp(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

// ---------------------------------------------------------- byte helpers

void PutU16(std::string* s, uint16_t v) { s->append(reinterpret_cast<const char*>(&v), 2); }
void PutU32(std::string* s, uint32_t v) { s->append(reinterpret_cast<const char*>(&v), 4); }
void PutU64(std::string* s, uint64_t v) { s->append(reinterpret_cast<const char*>(&v), 8); }

template <class T>
T LoadLE(const std::byte* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

// Bounds-checked sequential reader over [begin, end) of a buffer.
class Cursor {
 public:
  Cursor(const std::byte* data, size_t pos, size_t end) : data_(data), pos_(pos), end_(end) {}
  template <class T>
  bool Read(T* out) {
    if (end_ - pos_ < sizeof(T)) return false;
    *out = LoadLE<T>(data_ + pos_);
    pos_ += sizeof(T);
    return true;
  }
  bool ReadBytes(size_t n, std::string* out) {
    if (end_ - pos_ < n) return false;
    out->assign(reinterpret_cast<const char*>(data_ + pos_), n);
    pos_ += n;
    return true;
  }
  size_t pos() const { return pos_; }

 private:
  const std::byte* data_;
  size_t pos_;
  size_t end_;
};

std::string Hex32(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08x", v);
  return buf;
}

std::string Printable(std::string_view name) {
  std::string out;
  for (char c : name) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7F) {
      out.push_back(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02x", u);
      out += buf;
    }
  }
  return out;
}

std::string ErrnoText() { return std::strerror(errno); }

}  // namespace

// ------------------------------------------------------------------ public

std::string DTypeName(DType dtype) {
  switch (dtype) {
    case DType::kFloat32: return "float32";
    case DType::kInt32: return "int32";
    case DType::kInt64: return "int64";
    case DType::kFloat16: return "float16";
  }
  return "dtype(" + std::to_string(static_cast<uint32_t>(dtype)) + ")";
}

size_t DTypeSize(DType dtype) {
  switch (dtype) {
    case DType::kFloat32: return 4;
    case DType::kInt32: return 4;
    case DType::kInt64: return 8;
    case DType::kFloat16: return 2;
  }
  return 0;
}

uint32_t Crc32cPortable(const void* data, size_t size, uint32_t crc) {
  const auto* p = static_cast<const unsigned char*>(data);
  uint32_t c = ~crc;
  while (size >= 8) {
    uint32_t lo, hi;
    std::memcpy(&lo, p, 4);
    std::memcpy(&hi, p + 4, 4);
    lo ^= c;
    c = kCrcTables[7][lo & 0xFF] ^ kCrcTables[6][(lo >> 8) & 0xFF] ^
        kCrcTables[5][(lo >> 16) & 0xFF] ^ kCrcTables[4][lo >> 24] ^
        kCrcTables[3][hi & 0xFF] ^ kCrcTables[2][(hi >> 8) & 0xFF] ^
        kCrcTables[1][(hi >> 16) & 0xFF] ^ kCrcTables[0][hi >> 24];
    p += 8;
    size -= 8;
  }
  while (size--) c = (c >> 8) ^ kCrcTables[0][(c ^ *p++) & 0xFF];
  return ~c;
}

uint32_t Crc32c(const void* data, size_t size, uint32_t crc) {
#if defined(__SSE4_2__) && defined(__x86_64__)
  const auto* p = static_cast<const unsigned char*>(data);
  uint64_t c = static_cast<uint32_t>(~crc);
  while (size >= 8) {
    uint64_t v;
    std::memcpy(&v, p, 8);
    c = _mm_crc32_u64(c, v);
    p += 8;
    size -= 8;
  }
  uint32_t c32 = static_cast<uint32_t>(c);
  while (size--) c32 = _mm_crc32_u8(c32, *p++);
  return ~c32;
#else
  return Crc32cPortable(data, size, crc);
#endif
}

std::string FormatDims(std::span<const int64_t> dims) {
  std::string s = "[";
  for (size_t i = 0; i < dims.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(dims[i]);
  }
  return s + "]";
}

// ------------------------------------------------------------------ writer

Status TensorFileWriter::Add(std::string_view name, DType dtype, std::span<const int64_t> dims,
                             const void* data, size_t count) {
  const std::string what = "tensor '" + Printable(name) + "'";
  if (name.empty()) return Status::InvalidArgument("tensor name is empty");
  if (name.size() > std::numeric_limits<uint16_t>::max()) {
    return Status::InvalidArgument(what.substr(0, 80) + "...: name longer than 65535 bytes");
  }
  if (Contains(name)) return Status::InvalidArgument(what + ": duplicate tensor name");
  if (dims.size() > static_cast<size_t>(kMaxTensorRank)) {
    return Status::InvalidArgument(what + ": rank " + std::to_string(dims.size()) +
                                   " exceeds the maximum " + std::to_string(kMaxTensorRank));
  }
  // Product of dims, refusing overflow (each dim <= 2^32-1, product must fit
  // in a byte count below 2^62).
  uint64_t n = 1;
  for (int64_t d : dims) {
    if (d < 0 || d > static_cast<int64_t>(std::numeric_limits<uint32_t>::max())) {
      return Status::InvalidArgument(what + ": dim " + std::to_string(d) + " out of range in " +
                                     FormatDims(dims));
    }
    if (d != 0 && n > (uint64_t{1} << 60) / static_cast<uint64_t>(d)) {
      return Status::InvalidArgument(what + ": dims " + FormatDims(dims) + " are too large");
    }
    n *= static_cast<uint64_t>(d);
  }
  if (n != count) {
    return Status::InvalidArgument(what + ": dims " + FormatDims(dims) + " hold " +
                                   std::to_string(n) + " elements but " + std::to_string(count) +
                                   " were given");
  }
  Entry e;
  e.name.assign(name);
  e.dtype = dtype;
  e.dims.assign(dims.begin(), dims.end());
  e.bytes.assign(static_cast<const char*>(data), count * DTypeSize(dtype));
  entries_.push_back(std::move(e));
  return Status::Ok();
}

Status TensorFileWriter::AddFloat32(std::string_view name, std::span<const int64_t> dims,
                                    std::span<const float> data) {
  return Add(name, DType::kFloat32, dims, data.data(), data.size());
}
Status TensorFileWriter::AddInt32(std::string_view name, std::span<const int64_t> dims,
                                  std::span<const int32_t> data) {
  return Add(name, DType::kInt32, dims, data.data(), data.size());
}
Status TensorFileWriter::AddInt64(std::string_view name, std::span<const int64_t> dims,
                                  std::span<const int64_t> data) {
  return Add(name, DType::kInt64, dims, data.data(), data.size());
}

Status TensorFileWriter::AddFloat16(std::string_view name, std::initializer_list<int64_t> dims,
                                    std::span<const float> data) {
  std::vector<uint16_t> halves(data.size());
  for (size_t i = 0; i < data.size(); ++i) {
    if (!std::isfinite(data[i]) || std::fabs(data[i]) > 65504.0f) {
      return Status::InvalidArgument("tensor '" + std::string(name) + "': value " + std::to_string(data[i]) +
                                     " at " + std::to_string(i) + " does not fit float16");
    }
    halves[i] = FloatToHalf(data[i]);
  }
  return Add(name, DType::kFloat16, std::span<const int64_t>(dims.begin(), dims.size()), halves.data(),
             halves.size());
}

uint16_t FloatToHalf(float value) {
  uint32_t f;
  std::memcpy(&f, &value, 4);
  const uint32_t sign = (f >> 16) & 0x8000u;
  const uint32_t abs = f & 0x7FFFFFFFu;
  if (abs >= 0x7F800000u) return static_cast<uint16_t>(sign | 0x7C00u | (abs > 0x7F800000u ? 0x200u : 0));
  if (abs >= 0x477FF000u) return static_cast<uint16_t>(sign | 0x7C00u);  // rounds past 65504: infinity
  if (abs < 0x38800000u) {  // below the smallest normal half: subnormal or zero
    if (abs < 0x33000000u) return static_cast<uint16_t>(sign);
    const uint32_t mantissa = (abs & 0x7FFFFFu) | 0x800000u;
    const int shift = 126 - static_cast<int>(abs >> 23);  // 14..24
    uint32_t half = mantissa >> shift;
    const uint32_t rest = mantissa & ((1u << shift) - 1), halfway = 1u << (shift - 1);
    if (rest > halfway || (rest == halfway && (half & 1u))) ++half;
    return static_cast<uint16_t>(sign | half);
  }
  uint32_t half = ((abs >> 13) - (112u << 10));
  const uint32_t rest = abs & 0x1FFFu;
  if (rest > 0x1000u || (rest == 0x1000u && (half & 1u))) ++half;
  return static_cast<uint16_t>(sign | half);
}

float HalfToFloat(uint16_t half) {
  const uint32_t sign = static_cast<uint32_t>(half & 0x8000u) << 16;
  uint32_t exponent = (half >> 10) & 0x1Fu, mantissa = half & 0x3FFu, f;
  if (exponent == 0x1F) {
    f = sign | 0x7F800000u | (mantissa << 13);
  } else if (exponent != 0) {
    f = sign | ((exponent + 112u) << 23) | (mantissa << 13);
  } else if (mantissa == 0) {
    f = sign;
  } else {  // subnormal: normalize
    int e = -1;
    do {
      ++e;
      mantissa <<= 1;
    } while ((mantissa & 0x400u) == 0);
    f = sign | ((112u - e) << 23) | ((mantissa & 0x3FFu) << 13);
  }
  float out;
  std::memcpy(&out, &f, 4);
  return out;
}

bool TensorFileWriter::Contains(std::string_view name) const {
  for (const Entry& e : entries_) {
    if (e.name == name) return true;
  }
  return false;
}

std::string TensorFileWriter::Serialize() const {
  // Layout: header size first, then data offsets.
  uint64_t header_size = kFixedHeaderSize;
  for (const Entry& e : entries_) {
    header_size += 2 + e.name.size() + 4 + 4 + 4 * e.dims.size() + 8 + 8 + 4;
  }
  std::vector<uint64_t> offsets(entries_.size());
  uint64_t end = header_size + 4;
  for (size_t i = 0; i < entries_.size(); ++i) {
    offsets[i] = AlignUp(end, kDataAlignment);
    end = offsets[i] + entries_[i].bytes.size();
  }
  const uint64_t file_size = end;

  std::string out;
  out.reserve(file_size);
  out.append(kTensorFileMagic, 8);
  PutU32(&out, kTensorFileVersion);
  PutU32(&out, static_cast<uint32_t>(entries_.size()));
  PutU64(&out, header_size);
  PutU64(&out, file_size);
  for (size_t i = 0; i < entries_.size(); ++i) {
    const Entry& e = entries_[i];
    PutU16(&out, static_cast<uint16_t>(e.name.size()));
    out += e.name;
    PutU32(&out, static_cast<uint32_t>(e.dtype));
    PutU32(&out, static_cast<uint32_t>(e.dims.size()));
    for (int64_t d : e.dims) PutU32(&out, static_cast<uint32_t>(d));
    PutU64(&out, offsets[i]);
    PutU64(&out, e.bytes.size());
    PutU32(&out, Crc32c(e.bytes.data(), e.bytes.size()));
  }
  PutU32(&out, Crc32c(out.data(), out.size()));
  for (size_t i = 0; i < entries_.size(); ++i) {
    out.resize(offsets[i], '\0');
    out += entries_[i].bytes;
  }
  return out;
}

Status TensorFileWriter::WriteFile(const std::string& path) const {
  const std::string image = Serialize();
  static std::atomic<unsigned> counter{0};
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + "-" +
                          std::to_string(counter.fetch_add(1));
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    return Status::IoError("cannot create '" + tmp + "' for tensor file '" + path +
                           "': " + ErrnoText());
  }
  bool ok = std::fwrite(image.data(), 1, image.size(), f) == image.size();
  ok = (std::fflush(f) == 0) && ok;
  ok = ok && (::fsync(::fileno(f)) == 0);
  const std::string err = ok ? "" : ErrnoText();
  ok = (std::fclose(f) == 0) && ok;
  if (!ok) {
    std::remove(tmp.c_str());
    return Status::IoError("writing tensor file '" + path + "' failed: " +
                           (err.empty() ? ErrnoText() : err));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string e = ErrnoText();
    std::remove(tmp.c_str());
    return Status::IoError("cannot rename '" + tmp + "' to '" + path + "': " + e);
  }
  return Status::Ok();
}

// ------------------------------------------------------------------ reader

namespace {

// Validates `bytes[0, size)` and fills the tables of `tf`.
Status ParseImage(const std::byte* bytes, size_t size, const std::string& context,
                  std::vector<TensorInfo>* infos, std::vector<uint64_t>* offsets) {
  auto corrupt = [&](const std::string& m) { return Status::Corrupt(context + ": " + m); };
  if (size < 8) {
    return corrupt("truncated: " + std::to_string(size) +
                   " bytes is shorter than the 8-byte magic");
  }
  if (std::memcmp(bytes, kTensorFileMagic, 8) != 0) {
    return corrupt("bad magic: not a mocapnet tensor file (expected \"MNTENSOR\")");
  }
  if (size < 12) return corrupt("truncated: " + std::to_string(size) + " bytes, no version field");
  const uint32_t version = LoadLE<uint32_t>(bytes + 8);
  if (version != kTensorFileVersion) {
    return corrupt("unsupported format version " + std::to_string(version) +
                   " (this build reads version " + std::to_string(kTensorFileVersion) + ")");
  }
  if (size < kFixedHeaderSize) {
    return corrupt("truncated: " + std::to_string(size) + " bytes is shorter than the " +
                   std::to_string(kFixedHeaderSize) + "-byte fixed header");
  }
  const uint32_t count = LoadLE<uint32_t>(bytes + 12);
  const uint64_t header_size = LoadLE<uint64_t>(bytes + 16);
  const uint64_t file_size = LoadLE<uint64_t>(bytes + 24);
  auto truncated = [&] {
    return corrupt("truncated: the file has " + std::to_string(size) +
                   " bytes but its header records " + std::to_string(file_size));
  };
  if (header_size < kFixedHeaderSize || header_size > size - 4) {
    if (file_size > size) return truncated();
    return corrupt("header size " + std::to_string(header_size) +
                   " is out of range for a file of " + std::to_string(size) + " bytes");
  }
  const uint32_t stored_header_crc = LoadLE<uint32_t>(bytes + header_size);
  const uint32_t header_crc = Crc32c(bytes, header_size);
  if (stored_header_crc != header_crc) {
    return corrupt("header checksum mismatch (stored " + Hex32(stored_header_crc) +
                   ", computed " + Hex32(header_crc) + ")");
  }
  if (file_size > size) return truncated();
  if (file_size < size) {
    return corrupt(std::to_string(size - file_size) +
                   " unexpected trailing bytes after the recorded end at byte " +
                   std::to_string(file_size));
  }
  if (count > (header_size - kFixedHeaderSize) / kMinEntrySize) {
    return corrupt("tensor count " + std::to_string(count) + " does not fit a " +
                   std::to_string(header_size) + "-byte header");
  }

  infos->clear();
  offsets->clear();
  infos->reserve(count);
  offsets->reserve(count);
  std::vector<uint64_t> sizes;
  std::vector<uint32_t> crcs;
  std::unordered_set<std::string> names;
  Cursor cur(bytes, kFixedHeaderSize, header_size);
  uint64_t prev_end = header_size + 4;
  for (uint32_t i = 0; i < count; ++i) {
    const std::string entry = "tensor table entry " + std::to_string(i);
    auto bad_entry = [&](const std::string& m) { return corrupt(entry + ": " + m); };
    uint16_t name_len = 0;
    TensorInfo info;
    if (!cur.Read(&name_len)) return bad_entry("truncated");
    if (name_len == 0) return bad_entry("empty name");
    if (!cur.ReadBytes(name_len, &info.name)) return bad_entry("truncated name");
    const std::string what = "tensor '" + Printable(info.name) + "'";
    auto bad = [&](const std::string& m) { return corrupt(what + ": " + m); };
    if (!names.insert(info.name).second) return bad("duplicate tensor name");
    uint32_t dtype = 0, rank = 0;
    if (!cur.Read(&dtype) || !cur.Read(&rank)) return bad("truncated table entry");
    info.dtype = static_cast<DType>(dtype);
    const size_t elem = DTypeSize(info.dtype);
    if (elem == 0) return bad("unknown dtype " + std::to_string(dtype));
    if (rank > static_cast<uint32_t>(kMaxTensorRank)) {
      return bad("rank " + std::to_string(rank) + " exceeds the maximum " +
                 std::to_string(kMaxTensorRank));
    }
    uint64_t n = 1;
    bool overflow = false;
    for (uint32_t r = 0; r < rank; ++r) {
      uint32_t d = 0;
      if (!cur.Read(&d)) return bad("truncated dims");
      info.dims.push_back(d);
      if (d != 0 && n > (uint64_t{1} << 60) / d) overflow = true;
      n = overflow ? 0 : n * d;
    }
    if (overflow) return bad("dims " + FormatDims(info.dims) + " are too large");
    info.num_elements = static_cast<int64_t>(n);
    uint64_t offset = 0, nbytes = 0;
    uint32_t crc = 0;
    if (!cur.Read(&offset) || !cur.Read(&nbytes) || !cur.Read(&crc)) {
      return bad("truncated table entry");
    }
    if (nbytes != n * elem) {
      return bad("data size " + std::to_string(nbytes) + " bytes does not match " +
                 DTypeName(info.dtype) + " dims " + FormatDims(info.dims) + " (" +
                 std::to_string(n * elem) + " bytes)");
    }
    if (offset != AlignUp(prev_end, kDataAlignment)) {
      return bad("data offset " + std::to_string(offset) + " is not where the format puts it (" +
                 std::to_string(AlignUp(prev_end, kDataAlignment)) + ")");
    }
    if (offset > size || nbytes > size - offset) {
      return bad("data [" + std::to_string(offset) + ", +" + std::to_string(nbytes) +
                 ") runs past the end of the " + std::to_string(size) + "-byte file");
    }
    for (uint64_t p = prev_end; p < offset; ++p) {
      if (bytes[p] != std::byte{0}) return bad("non-zero padding byte at " + std::to_string(p));
    }
    prev_end = offset + nbytes;
    infos->push_back(std::move(info));
    offsets->push_back(offset);
    sizes.push_back(nbytes);
    crcs.push_back(crc);
  }
  if (cur.pos() != header_size) {
    return corrupt("tensor table ends at byte " + std::to_string(cur.pos()) +
                   " but the header size is " + std::to_string(header_size));
  }
  if (prev_end != file_size) {
    return corrupt("the last tensor ends at byte " + std::to_string(prev_end) +
                   " but the file has " + std::to_string(file_size));
  }
  for (size_t i = 0; i < infos->size(); ++i) {
    const uint32_t actual = Crc32c(bytes + (*offsets)[i], sizes[i]);
    if (actual != crcs[i]) {
      return corrupt("tensor '" + Printable((*infos)[i].name) + "': data checksum mismatch (stored " +
                     Hex32(crcs[i]) + ", computed " + Hex32(actual) + ")");
    }
  }
  return Status::Ok();
}

}  // namespace

std::string TensorFile::Context() const { return "tensor file '" + source_ + "'"; }

Result<TensorFile> TensorFile::Parse(std::string_view bytes, const std::string& source) {
  TensorFile tf;
  tf.source_ = source;
  tf.size_ = bytes.size();
  tf.bytes_.reset(new std::byte[bytes.size() == 0 ? 1 : bytes.size()]);
  std::memcpy(tf.bytes_.get(), bytes.data(), bytes.size());
  MOCAPNET_RETURN_IF_ERROR(ParseImage(tf.bytes_.get(), tf.size_, tf.Context(), &tf.infos_,
                                      &tf.offsets_));
  return tf;
}

Result<TensorFile> TensorFile::ReadFile(const std::string& path) {
  TensorFile tf;
  tf.source_ = path;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    const int e = errno;
    const std::string m = tf.Context() + ": cannot open: " + std::strerror(e);
    return e == ENOENT ? Status::NotFound(m) : Status::IoError(m);
  }
  struct Closer {
    std::FILE* f;
    ~Closer() { std::fclose(f); }
  } closer{f};
  if (std::fseek(f, 0, SEEK_END) != 0) return Status::IoError(tf.Context() + ": seek failed: " + ErrnoText());
  const long end = std::ftell(f);
  if (end < 0) return Status::IoError(tf.Context() + ": cannot tell size: " + ErrnoText());
  if (std::fseek(f, 0, SEEK_SET) != 0) return Status::IoError(tf.Context() + ": seek failed: " + ErrnoText());
  tf.size_ = static_cast<size_t>(end);
  tf.bytes_.reset(new std::byte[tf.size_ == 0 ? 1 : tf.size_]);
  if (std::fread(tf.bytes_.get(), 1, tf.size_, f) != tf.size_) {
    return Status::IoError(tf.Context() + ": read failed: " +
                           (std::ferror(f) ? ErrnoText() : std::string("short read")));
  }
  MOCAPNET_RETURN_IF_ERROR(ParseImage(tf.bytes_.get(), tf.size_, tf.Context(), &tf.infos_,
                                      &tf.offsets_));
  return tf;
}

const TensorInfo* TensorFile::Find(std::string_view name) const {
  for (const TensorInfo& info : infos_) {
    if (info.name == name) return &info;
  }
  return nullptr;
}

Result<const void*> TensorFile::Typed(std::string_view name, DType dtype,
                                      const std::span<const int64_t>* expected_dims) const {
  const TensorInfo* info = Find(name);
  const std::string what = Context() + ": tensor '" + Printable(name) + "'";
  if (info == nullptr) return Status::NotFound(what + ": not present");
  if (info->dtype != dtype) {
    return Status::Corrupt(what + ": dtype is " + DTypeName(info->dtype) + ", expected " +
                           DTypeName(dtype));
  }
  if (expected_dims != nullptr &&
      !std::equal(info->dims.begin(), info->dims.end(), expected_dims->begin(),
                  expected_dims->end())) {
    return Status::Corrupt(what + ": dims are " + FormatDims(info->dims) + ", expected " +
                           FormatDims(*expected_dims));
  }
  const size_t index = static_cast<size_t>(info - infos_.data());
  return static_cast<const void*>(bytes_.get() + offsets_[index]);
}

#define MOCAPNET_TYPED_ACCESSORS(Method, CType, DT)                                          \
  Result<std::span<const CType>> TensorFile::Method(std::string_view name) const {           \
    Result<const void*> p = Typed(name, DT, nullptr);                                        \
    if (!p.ok()) return p.status();                                                          \
    return std::span<const CType>(static_cast<const CType*>(*p),                             \
                                  static_cast<size_t>(Find(name)->num_elements));            \
  }                                                                                          \
  Result<std::span<const CType>> TensorFile::Method(                                         \
      std::string_view name, std::span<const int64_t> expected_dims) const {                 \
    Result<const void*> p = Typed(name, DT, &expected_dims);                                 \
    if (!p.ok()) return p.status();                                                          \
    return std::span<const CType>(static_cast<const CType*>(*p),                             \
                                  static_cast<size_t>(Find(name)->num_elements));            \
  }

MOCAPNET_TYPED_ACCESSORS(Float32, float, DType::kFloat32)
MOCAPNET_TYPED_ACCESSORS(Int32, int32_t, DType::kInt32)
MOCAPNET_TYPED_ACCESSORS(Int64, int64_t, DType::kInt64)

#undef MOCAPNET_TYPED_ACCESSORS

Result<std::vector<float>> TensorFile::Float16(std::string_view name,
                                               std::initializer_list<int64_t> expected_dims) const {
  const std::span<const int64_t> dims(expected_dims.begin(), expected_dims.size());
  Result<const void*> p = Typed(name, DType::kFloat16, &dims);
  if (!p.ok()) return p.status();
  const size_t n = static_cast<size_t>(Find(name)->num_elements);
  std::vector<float> out(n);
  const auto* bytes = static_cast<const unsigned char*>(*p);
  for (size_t i = 0; i < n; ++i) {
    uint16_t h;
    std::memcpy(&h, bytes + 2 * i, 2);
    out[i] = HalfToFloat(h);
  }
  return out;
}

}  // namespace mocapnet
