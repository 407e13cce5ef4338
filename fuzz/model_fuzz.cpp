// Model files: PoseModel::Load on a directory holding a tiny valid model
// (written once, in a memory-backed temp dir) with one file replaced by the
// input. The first byte chooses what the rest is:
//   0: manifest.json text (the tensor files stay valid);
//   1: the class B tensor file; its checksums (each tensor's data CRC, the
//      header CRC and the manifest's CRC of the file) are recomputed first,
//      or nearly every mutation would stop at the first checksum and the
//      table, shape and value checks behind it would never run;
//   2: a tensor file image for TensorFile::Parse as is (checksums included),
//      every tensor then read through its typed view.
// MOCAPNET_FUZZ_WRITE_SEEDS=DIR makes the binary write one seed per mode
// into DIR and exit (scripts/fuzz-seeds.sh).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "mocapnet/bvh.h"
#include "mocapnet/pose_model.h"
#include "mocapnet/tensor_file.h"
#include "tiny_model.h"

using namespace mocapnet;

namespace {

std::string directory;
nlohmann::json manifest;   // of the valid model
std::string class_b_name;  // the file of classes[0]

template <class T>
T Load(const std::string& f, size_t at) {
  T v;
  std::memcpy(&v, f.data() + at, sizeof v);
  return v;
}
void StoreCrc(std::string* f, size_t at, uint32_t crc) { std::memcpy(f->data() + at, &crc, sizeof crc); }

// Walks the tensor table as far as it is well formed (tensor_file.h),
// rewriting each entry's data CRC, then the header CRC.
void FixChecksums(std::string* f) {
  if (f->size() < 32) return;
  const uint32_t count = Load<uint32_t>(*f, 12);
  const uint64_t header = Load<uint64_t>(*f, 16);
  if (header < 32 || header > f->size() - 4) return;
  size_t p = 32;
  for (uint32_t t = 0; t < count; ++t) {
    if (p + 2 > header) break;
    p += 2 + Load<uint16_t>(*f, p);
    if (p + 8 > header) break;
    const uint32_t rank = Load<uint32_t>(*f, p + 4);
    if (rank > kMaxTensorRank) break;
    p += 8 + 4 * static_cast<size_t>(rank);
    if (p + 20 > header) break;
    const uint64_t offset = Load<uint64_t>(*f, p), bytes = Load<uint64_t>(*f, p + 8);
    if (offset <= f->size() && bytes <= f->size() - offset) StoreCrc(f, p + 16, Crc32c(f->data() + offset, bytes));
    p += 20;
  }
  StoreCrc(f, header, Crc32c(f->data(), header));
}

// A refused input must say what is wrong (every reader error names it).
void CheckRefusal(const Status& status) {
  if (status.ok() || !status.message().empty()) return;
  std::fprintf(stderr, "refused without a message: %s\n", status.ToString().c_str());
  std::abort();
}

void Write(const std::string& name, std::string_view bytes) {
  if (!WriteFileAtomically(directory + "/" + name, bytes).ok()) {
    std::fprintf(stderr, "cannot write %s/%s\n", directory.c_str(), name.c_str());
    std::abort();
  }
}

void WriteSeeds(const std::string& out) {
  const std::string m = ReadWholeFile(directory + "/manifest.json").value();
  const std::string b = ReadWholeFile(directory + "/" + class_b_name).value();
  Status s = WriteFileAtomically(out + "/manifest", std::string(1, '\0') + m);
  if (s.ok()) s = WriteFileAtomically(out + "/class-tensors", std::string(1, '\1') + b);
  if (s.ok()) s = WriteFileAtomically(out + "/tensor-file", std::string(1, '\2') + b);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.ToString().c_str());
    std::exit(1);
  }
  std::exit(0);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  directory = fuzzing::TempDirectory("model-fuzz");
  Status saved = fuzzing::TinyModel()->Save(directory);
  if (!saved.ok()) {
    std::fprintf(stderr, "%s\n", saved.ToString().c_str());
    std::abort();
  }
  manifest = nlohmann::json::parse(ReadWholeFile(directory + "/manifest.json").value());
  class_b_name = manifest["classes"][0]["file"].get<std::string>();
  if (const char* seeds = std::getenv("MOCAPNET_FUZZ_WRITE_SEEDS")) WriteSeeds(seeds);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const int mode = data[0] % 3;
  std::string rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (mode == 0) {
    Write("manifest.json", rest);
    CheckRefusal(PoseModel::Load(directory).status());
  } else if (mode == 1) {
    FixChecksums(&rest);
    nlohmann::json m = manifest;
    m["classes"][0]["file"] = "fuzzed.mnt";
    m["classes"][0]["bytes"] = rest.size();
    m["classes"][0]["crc32c"] = Crc32c(rest.data(), rest.size());
    Write("fuzzed.mnt", rest);
    Write("manifest.json", m.dump());
    CheckRefusal(PoseModel::Load(directory).status());
  } else {
    Result<TensorFile> f = TensorFile::Parse(rest, "fuzz input");
    if (!f.ok()) return 0;
    for (const TensorInfo& t : f->tensors()) {
      switch (t.dtype) {
        case DType::kFloat32: CheckRefusal(f->Float32(t.name, t.dims).status()); break;
        case DType::kInt32: CheckRefusal(f->Int32(t.name, t.dims).status()); break;
        case DType::kInt64: CheckRefusal(f->Int64(t.name, t.dims).status()); break;
        case DType::kFloat16:
          if (t.dims.size() == 1) CheckRefusal(f->Float16(t.name, {t.dims[0]}).status());
          break;
      }
    }
  }
  return 0;
}
