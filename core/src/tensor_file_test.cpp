#include "mocapnet/tensor_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

namespace mocapnet {
namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::path(::testing::TempDir()) / ("tensor_file_test_" + name)).string();
}

std::string SmallImage() {
  TensorFileWriter w;
  const std::vector<float> a = {1.5f, -2.25f, 3.0f, 0.0f, -0.0f, 1e-38f};
  const std::vector<int32_t> b = {7, -8, 9};
  const std::vector<int64_t> c = {int64_t{1} << 40, -5};
  EXPECT_TRUE(w.AddFloat32("a", {2, 3}, a).ok());
  EXPECT_TRUE(w.AddInt32("b.int", {3}, b).ok());
  EXPECT_TRUE(w.AddInt64("c", {2, 1}, c).ok());
  return w.Serialize();
}

void PutU32(std::string* s, size_t at, uint32_t v) { std::memcpy(s->data() + at, &v, 4); }
uint64_t GetU64(const std::string& s, size_t at) {
  uint64_t v;
  std::memcpy(&v, s.data() + at, 8);
  return v;
}
// Recomputes the header checksum after a deliberate header edit.
void FixHeaderCrc(std::string* s) {
  const uint64_t h = GetU64(*s, 16);
  PutU32(s, h, Crc32c(s->data(), h));
}

TEST(Crc32cTest, KnownVectorsAndImplementationsAgree) {
  EXPECT_EQ(Crc32c("123456789", 9), 0xE3069283u);
  EXPECT_EQ(Crc32cPortable("123456789", 9), 0xE3069283u);
  EXPECT_EQ(Crc32c("", 0), 0u);
  std::mt19937 rng(3);
  std::string data(10007, '\0');
  for (char& c : data) c = static_cast<char>(rng());
  for (size_t len : {0, 1, 7, 8, 9, 63, 64, 1000, 10007}) {
    EXPECT_EQ(Crc32c(data.data(), len), Crc32cPortable(data.data(), len)) << len;
  }
  // Incremental == one shot.
  EXPECT_EQ(Crc32c(data.data() + 100, data.size() - 100, Crc32c(data.data(), 100)),
            Crc32c(data.data(), data.size()));
}

TEST(TensorFileTest, RoundTripIsBitExact) {
  TensorFileWriter w;
  std::vector<float> f(1000);
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-1e6f, 1e6f);
  for (float& v : f) v = u(rng);
  f[3] = std::numeric_limits<float>::quiet_NaN();
  f[4] = -std::numeric_limits<float>::infinity();
  f[5] = std::numeric_limits<float>::denorm_min();
  const uint32_t payload = 0x7FC01234u;  // NaN with a payload
  std::memcpy(&f[6], &payload, 4);
  ASSERT_TRUE(w.AddFloat32("weights/layer0", {10, 10, 10}, f).ok());
  const float scalar = 42.0f;
  ASSERT_TRUE(w.AddFloat32("scalar", std::span<const int64_t>(), {&scalar, 1}).ok());
  ASSERT_TRUE(w.AddFloat32("empty", {0, 5}, std::span<const float>()).ok());
  const std::vector<int32_t> ints = {1, 2, 3, -4};
  ASSERT_TRUE(w.AddInt32("ints", {4}, ints).ok());
  const std::string path = TempPath("roundtrip.mnt");
  ASSERT_TRUE(w.WriteFile(path).ok());

  Result<TensorFile> r = TensorFile::ReadFile(path);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const TensorFile& t = *r;
  ASSERT_EQ(t.tensors().size(), 4u);
  EXPECT_EQ(t.tensors()[0].name, "weights/layer0");
  EXPECT_EQ(t.tensors()[1].name, "scalar");
  Result<std::span<const float>> got = t.Float32("weights/layer0", {10, 10, 10});
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  ASSERT_EQ(got->size(), f.size());
  EXPECT_EQ(std::memcmp(got->data(), f.data(), f.size() * 4), 0);
  Result<std::span<const float>> s = t.Float32("scalar");
  ASSERT_TRUE(s.ok());
  EXPECT_TRUE(t.Find("scalar")->dims.empty());
  EXPECT_EQ(t.Find("scalar")->num_elements, 1);
  EXPECT_EQ((*s)[0], 42.0f);
  Result<std::span<const float>> e = t.Float32("empty", {0, 5});
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->size(), 0u);
  Result<std::span<const int32_t>> i = t.Int32("ints");
  ASSERT_TRUE(i.ok());
  EXPECT_EQ(std::vector<int32_t>(i->begin(), i->end()), ints);
  // Data is 64-byte aligned in the file and 16-byte aligned in memory.
  EXPECT_EQ(reinterpret_cast<uintptr_t>(got->data()) % 16, 0u);

  // Writing the same tensors again gives the same bytes (canonical format).
  std::ifstream in(path, std::ios::binary);
  const std::string disk((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(disk, w.Serialize());
}

TEST(TensorFileTest, EmptyFileRoundTrips) {
  TensorFileWriter w;
  Result<TensorFile> r = TensorFile::Parse(w.Serialize(), "empty");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->tensors().empty());
}

TEST(TensorFileTest, MissingFileIsNotFound) {
  Result<TensorFile> r = TensorFile::ReadFile(TempPath("does-not-exist.mnt"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kNotFound);
  EXPECT_NE(r.status().message().find("does-not-exist.mnt"), std::string::npos);
}

TEST(TensorFileTest, EveryTruncationIsRefused) {
  const std::string image = SmallImage();
  ASSERT_TRUE(TensorFile::Parse(image, "x").ok());
  for (size_t len = 0; len < image.size(); ++len) {
    Result<TensorFile> r = TensorFile::Parse(std::string_view(image).substr(0, len), "cut.mnt");
    ASSERT_FALSE(r.ok()) << "length " << len;
    EXPECT_EQ(r.status().code(), Status::Code::kCorrupt);
    EXPECT_NE(r.status().message().find("cut.mnt"), std::string::npos);
  }
  // A truncated file on disk says so.
  const std::string path = TempPath("truncated.mnt");
  {
    std::ofstream out(path, std::ios::binary);
    out.write(image.data(), static_cast<std::streamsize>(image.size() - 3));
  }
  Result<TensorFile> r = TensorFile::ReadFile(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("truncated"), std::string::npos) << r.status().ToString();
}

TEST(TensorFileTest, EveryFlippedByteIsRefused) {
  const std::string image = SmallImage();
  for (size_t i = 0; i < image.size(); ++i) {
    for (unsigned char bit : {0x01, 0x80}) {
      std::string bad = image;
      bad[i] = static_cast<char>(bad[i] ^ bit);
      Result<TensorFile> r = TensorFile::Parse(bad, "flip.mnt");
      ASSERT_FALSE(r.ok()) << "byte " << i << " bit " << int(bit);
      EXPECT_EQ(r.status().code(), Status::Code::kCorrupt);
    }
  }
}

TEST(TensorFileTest, DataCorruptionNamesTheTensor) {
  std::string image = SmallImage();
  // Flip a byte inside tensor "b.int"'s data.
  Result<TensorFile> ok = TensorFile::Parse(image, "x");
  ASSERT_TRUE(ok.ok());
  Result<std::span<const int32_t>> b = ok->Int32("b.int");
  ASSERT_TRUE(b.ok());
  // Offset of b.int's data within the image: find it by value.
  const int32_t nine = 9;
  const size_t at = image.rfind(std::string(reinterpret_cast<const char*>(&nine), 4));
  ASSERT_NE(at, std::string::npos);
  image[at] ^= 0x10;
  Result<TensorFile> r = TensorFile::Parse(image, "model.mnt");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("'b.int'"), std::string::npos) << r.status().ToString();
  EXPECT_NE(r.status().message().find("checksum"), std::string::npos) << r.status().ToString();
  EXPECT_NE(r.status().message().find("model.mnt"), std::string::npos);
}

TEST(TensorFileTest, WrongMagicAndVersionRefused) {
  std::string bad_magic = SmallImage();
  bad_magic[0] = 'X';
  Result<TensorFile> r = TensorFile::Parse(bad_magic, "m");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("magic"), std::string::npos) << r.status().ToString();

  std::string v2 = SmallImage();
  PutU32(&v2, 8, 2);
  FixHeaderCrc(&v2);  // a well-formed future-version file
  r = TensorFile::Parse(v2, "v");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("version 2"), std::string::npos) << r.status().ToString();

  r = TensorFile::Parse("this is not a tensor file at all, just text", "t");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kCorrupt);
}

TEST(TensorFileTest, TrailingBytesRefused) {
  std::string image = SmallImage() + std::string(1, '\0');
  Result<TensorFile> r = TensorFile::Parse(image, "t");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("trailing"), std::string::npos) << r.status().ToString();
}

// A header with valid checksums but hostile contents must be refused without
// large allocations or out-of-bounds reads.
TEST(TensorFileTest, HostileHeadersWithValidChecksumsRefused) {
  auto build = [](uint32_t count, const std::string& table) {
    std::string s(kTensorFileMagic, 8);
    const uint32_t version = 1;
    const uint64_t header = 32 + table.size();
    const uint64_t file = header + 4;
    s.append(reinterpret_cast<const char*>(&version), 4);
    s.append(reinterpret_cast<const char*>(&count), 4);
    s.append(reinterpret_cast<const char*>(&header), 8);
    s.append(reinterpret_cast<const char*>(&file), 8);
    s += table;
    const uint32_t crc = Crc32c(s.data(), s.size());
    s.append(reinterpret_cast<const char*>(&crc), 4);
    return s;
  };
  auto entry = [](const std::string& name, uint32_t dtype, std::vector<uint32_t> dims,
                  uint64_t offset, uint64_t size) {
    std::string e;
    const uint16_t n = static_cast<uint16_t>(name.size());
    e.append(reinterpret_cast<const char*>(&n), 2);
    e += name;
    const uint32_t rank = static_cast<uint32_t>(dims.size());
    e.append(reinterpret_cast<const char*>(&dtype), 4);
    e.append(reinterpret_cast<const char*>(&rank), 4);
    for (uint32_t d : dims) e.append(reinterpret_cast<const char*>(&d), 4);
    e.append(reinterpret_cast<const char*>(&offset), 8);
    e.append(reinterpret_cast<const char*>(&size), 8);
    const uint32_t crc = 0;
    e.append(reinterpret_cast<const char*>(&crc), 4);
    return e;
  };
  const std::vector<std::string> hostile = {
      build(0xFFFFFFFFu, ""),                                                   // huge count
      build(1, entry("x", 1, {0xFFFFFFFFu, 0xFFFFFFFFu, 0xFFFFFFFFu}, 64, 0)),  // overflow
      build(1, entry("x", 1, {1000000}, 64, 4000000)),                          // past the end
      build(1, entry("x", 9, {1}, 64, 4)),                                      // bad dtype
      build(1, entry("x", 1, std::vector<uint32_t>(9, 1), 64, 4)),              // rank 9
      build(1, entry("x", 1, {2}, 64, 4)),                                      // size != dims
      build(2, entry("x", 1, {0}, 64, 0) + entry("x", 1, {0}, 64, 0)),          // duplicate
      build(1, entry("", 1, {0}, 64, 0)),                                       // empty name
      build(1, entry("x", 1, {1}, 0, 4)),                                       // offset in header
  };
  for (size_t i = 0; i < hostile.size(); ++i) {
    Result<TensorFile> r = TensorFile::Parse(hostile[i], "hostile");
    ASSERT_FALSE(r.ok()) << "case " << i;
    EXPECT_EQ(r.status().code(), Status::Code::kCorrupt) << i;
  }
}

TEST(TensorFileTest, WriterRejectsBadTensors) {
  TensorFileWriter w;
  const std::vector<float> six(6, 1.0f);
  EXPECT_EQ(w.AddFloat32("", {6}, six).code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(w.AddFloat32("x", {2, 2}, six).code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(w.AddFloat32("x", {-6}, six).code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(w.AddFloat32("x", {1, 1, 1, 1, 1, 1, 1, 1, 6}, six).code(),
            Status::Code::kInvalidArgument);
  EXPECT_EQ(w.AddFloat32(std::string(70000, 'n'), {6}, six).code(), Status::Code::kInvalidArgument);
  EXPECT_TRUE(w.AddFloat32("x", {2, 3}, six).ok());
  EXPECT_EQ(w.AddFloat32("x", {6}, six).code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(w.tensor_count(), 1u);
}

TEST(TensorFileTest, TypedAccessorsCheckNameDtypeAndDims) {
  Result<TensorFile> r = TensorFile::Parse(SmallImage(), "acc.mnt");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->Float32("nope").status().code(), Status::Code::kNotFound);
  EXPECT_EQ(r->Int32("a").status().code(), Status::Code::kCorrupt);  // a is float32
  Result<std::span<const float>> wrong = r->Float32("a", {3, 2});
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.status().message().find("[2, 3]"), std::string::npos) << wrong.status().ToString();
  EXPECT_NE(wrong.status().message().find("acc.mnt"), std::string::npos);
  EXPECT_TRUE(r->Float32("a", {2, 3}).ok());
  Result<std::span<const int64_t>> c = r->Int64("c", {2, 1});
  ASSERT_TRUE(c.ok());
  EXPECT_EQ((*c)[0], int64_t{1} << 40);
}

TEST(TensorFileTest, WriteFileIsAtomicAndReportsErrors) {
  TensorFileWriter w;
  const std::vector<float> v = {1, 2, 3};
  ASSERT_TRUE(w.AddFloat32("v", {3}, v).ok());
  Status s = w.WriteFile("/nonexistent-dir/x.mnt");
  EXPECT_EQ(s.code(), Status::Code::kIoError);
  const std::string dir = TempPath("atomic_dir");
  std::filesystem::create_directories(dir);
  ASSERT_TRUE(w.WriteFile(dir + "/x.mnt").ok());
  size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1u);  // no temporary left behind
}

TEST(Float16, ConvertsExactlyAndRoundsToNearestEven) {
  EXPECT_EQ(FloatToHalf(1.0f), 0x3C00);
  EXPECT_EQ(FloatToHalf(-2.5f), 0xC100);
  EXPECT_EQ(FloatToHalf(65504.0f), 0x7BFF);
  EXPECT_EQ(FloatToHalf(0.0f), 0x0000);
  EXPECT_EQ(FloatToHalf(-0.0f), 0x8000);
  EXPECT_EQ(FloatToHalf(5.9604645e-8f), 0x0001);  // the smallest subnormal
  EXPECT_EQ(FloatToHalf(1e-9f), 0x0000);          // underflows to zero
  // 1 + 2^-11 lies halfway between 1 and the next half: ties go to even (1).
  EXPECT_EQ(FloatToHalf(1.0f + 1.0f / 2048), 0x3C00);
  EXPECT_EQ(FloatToHalf(1.0f + 3.0f / 2048), 0x3C02);
  for (uint32_t h = 0; h < 0x7C00; ++h) {  // every finite positive half survives the round trip
    ASSERT_EQ(FloatToHalf(HalfToFloat(static_cast<uint16_t>(h))), h) << h;
    ASSERT_EQ(FloatToHalf(HalfToFloat(static_cast<uint16_t>(h | 0x8000))), h | 0x8000) << h;
  }
  EXPECT_NEAR(HalfToFloat(FloatToHalf(0.1234567f)), 0.1234567f, 0.1234567f / 1024);
}

TEST(Float16, TensorsRoundTripAndRefuseWhatDoesNotFit) {
  TensorFileWriter w;
  const std::vector<float> values = {0.5f, -1.25f, 3.0e-3f, 1000.0f, -7.0f, 0.0f};
  ASSERT_TRUE(w.AddFloat16("h", {2, 3}, values).ok());
  EXPECT_FALSE(w.AddFloat16("big", {1}, std::vector<float>{70000.0f}).ok());
  EXPECT_FALSE(w.AddFloat16("nan", {1}, std::vector<float>{std::nanf("")}).ok());
  Result<TensorFile> f = TensorFile::Parse(w.Serialize(), "mem");
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  Result<std::vector<float>> back = f->Float16("h", {2, 3});
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  for (size_t i = 0; i < values.size(); ++i) EXPECT_EQ((*back)[i], HalfToFloat(FloatToHalf(values[i])));
  EXPECT_FALSE(f->Float16("h", {3, 2}).ok());  // dims checked
  EXPECT_FALSE(f->Float32("h").ok());          // dtype checked
  EXPECT_EQ(f->tensors()[0].dtype, DType::kFloat16);
}

}  // namespace
}  // namespace mocapnet
