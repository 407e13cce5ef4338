#include "mocapnet/pose_model.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <nlohmann/json.hpp>

#include "mocapnet/bvh.h"
#include "mocapnet/keypoint_json.h"
#include "mocapnet/keypoints.h"
#include "mocapnet/tensor_file.h"

namespace mocapnet {

namespace {

using json = nlohmann::json;
constexpr int kModelVersion = 1;
constexpr const char* kFormat = "mocapnet-model";
constexpr const char* kArmatureName = "cmu-daz-43";
constexpr double kMinInverseDepth = 0.05;  // 1000 / 20 m
constexpr double kMaxInverseDepth = 5.0;   // 1000 / 0.2 m

// Whether `j` holds `key` as the string `expected`. (j.value(key, "") would
// throw for a value of another type, and nothing may escape Load.)
bool HasString(const json& j, const char* key, const char* expected) {
  const auto it = j.find(key);
  return it != j.end() && it->is_string() && it->get_ref<const std::string&>() == expected;
}

// The integer in `j` if it is one and lies in [lo, hi]. (get<int>() and
// get<uint32_t>() wrap larger values silently: a manifest saying 2^32 + 4
// encoders would read as 4.)
std::optional<int64_t> IntegerIn(const json& j, int64_t lo, int64_t hi) {
  int64_t v = 0;
  if (j.is_number_unsigned()) {
    const uint64_t u = j.get<uint64_t>();
    if (u > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) return std::nullopt;
    v = static_cast<int64_t>(u);
  } else if (j.is_number_integer()) {
    v = j.get<int64_t>();
  } else {
    return std::nullopt;
  }
  if (v < lo || v > hi) return std::nullopt;
  return v;
}

std::vector<int> IntWidths(const MlpBankShape& shape) { return shape.widths; }

// Bank tensors under `prefix`: widths (int32) and per layer weight and bias
// (float16), in MlpBankParameters' row-major layout.
Status AppendBank(const MlpBank& bank, const std::string& prefix, TensorFileWriter* w) {
  const MlpBankParameters p = bank.ExportParameters();
  const MlpBankShape& s = p.shape;
  std::vector<int32_t> widths(s.widths.begin(), s.widths.end());
  MOCAPNET_RETURN_IF_ERROR(w->AddInt32(prefix + "widths", {static_cast<int64_t>(widths.size())}, widths));
  MOCAPNET_RETURN_IF_ERROR(w->AddInt32(prefix + "encoders", {1}, std::vector<int32_t>{s.num_encoders}));
  for (int l = 0; l < s.num_layers(); ++l) {
    const int64_t e = s.num_encoders, out = s.widths[l + 1], in = s.widths[l];
    MOCAPNET_RETURN_IF_ERROR(w->AddFloat16(prefix + "layer" + std::to_string(l) + ".weight", {e, out, in}, p.weights[l]));
    MOCAPNET_RETURN_IF_ERROR(w->AddFloat16(prefix + "layer" + std::to_string(l) + ".bias", {e, out}, p.biases[l]));
  }
  return Status::Ok();
}

Result<MlpBank> ReadBank(const TensorFile& f, const std::string& prefix, const MlpBankShape& expected,
                         WeightKind weights) {
  Result<std::span<const int32_t>> widths = f.Int32(prefix + "widths");
  if (!widths.ok()) return widths.status();
  Result<std::span<const int32_t>> encoders = f.Int32(prefix + "encoders", {1});
  if (!encoders.ok()) return encoders.status();
  MlpBankShape shape{(*encoders)[0], std::vector<int>(widths->begin(), widths->end())};
  if (!(shape == expected)) {
    return Status::Corrupt(f.Context() + ": bank '" + prefix + "' is " + shape.ToString() + ", the manifest says " +
                           expected.ToString());
  }
  MlpBankParameters p = MlpBankParameters::Zeros(shape);
  for (int l = 0; l < shape.num_layers(); ++l) {
    const int64_t e = shape.num_encoders, out = shape.widths[l + 1], in = shape.widths[l];
    Result<std::vector<float>> wl = f.Float16(prefix + "layer" + std::to_string(l) + ".weight", {e, out, in});
    if (!wl.ok()) return wl.status();
    Result<std::vector<float>> bl = f.Float16(prefix + "layer" + std::to_string(l) + ".bias", {e, out});
    if (!bl.ok()) return bl.status();
    p.weights[l] = std::move(*wl);
    p.biases[l] = std::move(*bl);
  }
  Result<MlpBank> bank = MlpBank::Create(p, weights);
  if (!bank.ok()) return bank.status().WithContext(f.Context() + ": bank '" + prefix + "'");
  return bank;
}

Status AppendScaler(const InputScaler& s, TensorFileWriter* w) {
  MOCAPNET_RETURN_IF_ERROR(w->AddFloat32("input.mean", {nsdm::kInputSize}, s.mean));
  return w->AddFloat32("input.inv_std", {nsdm::kInputSize}, s.inv_std);
}

Result<InputScaler> ReadScaler(const TensorFile& f) {
  Result<std::span<const float>> mean = f.Float32("input.mean", {nsdm::kInputSize});
  if (!mean.ok()) return mean.status();
  Result<std::span<const float>> inv = f.Float32("input.inv_std", {nsdm::kInputSize});
  if (!inv.ok()) return inv.status();
  InputScaler s{{mean->begin(), mean->end()}, {inv->begin(), inv->end()}};
  for (int i = 0; i < nsdm::kInputSize; ++i) {
    if (!std::isfinite(s.mean[i]) || !std::isfinite(s.inv_std[i]) || s.inv_std[i] <= 0) {
      return Status::Corrupt(f.Context() + ": input standardization " + std::to_string(i) + " is not finite/positive");
    }
  }
  return s;
}

json FileEntry(const std::string& directory, const std::string& name) {
  const std::string path = directory + "/" + name;
  Result<std::string> bytes = ReadWholeFile(path);
  json e = {{"file", name}};
  if (bytes.ok()) {
    e["bytes"] = bytes->size();
    e["crc32c"] = Crc32c(bytes->data(), bytes->size());
  }
  return e;
}

// Reads a tensor file listed in the manifest, checking its size and CRC.
Result<TensorFile> ReadListed(const std::string& directory, const json& entry) {
  if (!entry.is_object() || !entry.contains("file") || !entry["file"].is_string() || !entry.contains("bytes") ||
      !entry["bytes"].is_number_unsigned() || !entry.contains("crc32c") || !entry["crc32c"].is_number_unsigned()) {
    return Status::Corrupt(directory + "/manifest.json: a file entry lacks file, bytes or crc32c");
  }
  const std::string name = entry["file"].get<std::string>();
  if (name.find('/') != std::string::npos || name.find("..") != std::string::npos) {
    return Status::Corrupt(directory + "/manifest.json: file name '" + name + "' must be a plain name");
  }
  const std::string path = directory + "/" + name;
  Result<std::string> bytes = ReadWholeFile(path);
  if (!bytes.ok()) return bytes.status();
  // Compared as 64-bit numbers: a recorded CRC beyond 32 bits never matches.
  if (bytes->size() != entry["bytes"].get<uint64_t>() ||
      uint64_t{Crc32c(bytes->data(), bytes->size())} != entry["crc32c"].get<uint64_t>()) {
    return Status::Corrupt(path + ": size or checksum differs from manifest.json (mixed or damaged model files)");
  }
  return TensorFile::Parse(*bytes, path);
}

Result<MlpBankShape> ShapeFrom(const json& j, const std::string& where) {
  constexpr int64_t kMaxInt = std::numeric_limits<int>::max();
  if (!j.is_object() || !j.contains("encoders") || !j.contains("widths") || !j["widths"].is_array()) {
    return Status::Corrupt(where + ": expected {encoders, widths}");
  }
  const std::optional<int64_t> encoders = IntegerIn(j["encoders"], 0, kMaxInt);
  if (!encoders) return Status::Corrupt(where + ": encoders must be a non-negative integer below 2^31");
  MlpBankShape s;
  s.num_encoders = static_cast<int>(*encoders);
  for (const json& w : j["widths"]) {
    const std::optional<int64_t> width = IntegerIn(w, 0, kMaxInt);
    if (!width) return Status::Corrupt(where + ": widths must be non-negative integers below 2^31");
    s.widths.push_back(static_cast<int>(*width));
  }
  Status valid = s.Validate();
  if (!valid.ok()) return Status::Corrupt(where + ": " + valid.message());
  return s;
}

json ShapeJson(const MlpBankShape& s) { return {{"encoders", s.num_encoders}, {"widths", IntWidths(s)}}; }

Status SaveClass(const PoseClass& c, const std::string& path) {
  TensorFileWriter w;
  MOCAPNET_RETURN_IF_ERROR(AppendScaler(c.scaler, &w));
  std::vector<int32_t> channels(c.angle_channels.begin(), c.angle_channels.end());
  MOCAPNET_RETURN_IF_ERROR(w.AddInt32("angle_channels", {static_cast<int64_t>(channels.size())}, channels));
  MOCAPNET_RETURN_IF_ERROR(AppendBank(c.angles, "angles/", &w));
  MOCAPNET_RETURN_IF_ERROR(AppendBank(c.position, "position/", &w));
  MOCAPNET_RETURN_IF_ERROR(w.AddFloat32("position.mean", {3}, c.position_mean));
  MOCAPNET_RETURN_IF_ERROR(w.AddFloat32("position.std", {3}, c.position_std));
  std::vector<float> constants(c.constants.begin(), c.constants.end());
  MOCAPNET_RETURN_IF_ERROR(w.AddFloat32("constants", {canonical::kChannelCount}, constants));
  return w.WriteFile(path);
}

Result<PoseClass> LoadClass(const std::string& directory, const json& entry, double lambda, WeightKind weights) {
  const std::string where = directory + "/manifest.json class";
  if (!entry.contains("name") || !entry["name"].is_string() || !entry.contains("ry_center") ||
      !entry["ry_center"].is_number() || !entry.contains("ry_half_width") || !entry["ry_half_width"].is_number()) {
    return Status::Corrupt(where + ": expected name, ry_center and ry_half_width");
  }
  Result<TensorFile> f = ReadListed(directory, entry);
  if (!f.ok()) return f.status();
  const std::string name = entry["name"].get<std::string>();
  const double ry_center = entry["ry_center"].get<double>();
  const double ry_half_width = entry["ry_half_width"].get<double>();
  if (!std::isfinite(ry_center) || !(ry_half_width > 0 && ry_half_width <= 180)) {
    return Status::Corrupt(where + " '" + name + "': heading range out of bounds");
  }
  Result<InputScaler> scaler = ReadScaler(*f);
  if (!scaler.ok()) return scaler.status();
  Result<std::span<const int32_t>> channel_list = f->Int32("angle_channels");
  if (!channel_list.ok()) return channel_list.status();
  std::vector<int> channels;
  std::vector<bool> seen(canonical::kChannelCount, false);
  for (int32_t ch : *channel_list) {
    if (ch < 0 || ch >= canonical::kChannelCount || seen[ch] || !IsRotation(CanonicalArmature().channel_types[ch])) {
      return Status::Corrupt(f->Context() + ": angle channel " + std::to_string(ch) + " is invalid or repeated");
    }
    seen[ch] = true;
    channels.push_back(ch);
  }
  Result<MlpBank> angles = ReadBank(*f, "angles/", AngleBankShape(static_cast<int>(channels.size()), lambda), weights);
  if (!angles.ok()) return angles.status();
  Result<MlpBank> position = ReadBank(*f, "position/", PositionBankShape(lambda), weights);
  if (!position.ok()) return position.status();
  Result<std::span<const float>> pm = f->Float32("position.mean", {3});
  if (!pm.ok()) return pm.status();
  Result<std::span<const float>> ps = f->Float32("position.std", {3});
  if (!ps.ok()) return ps.status();
  Result<std::span<const float>> constants = f->Float32("constants", {canonical::kChannelCount});
  if (!constants.ok()) return constants.status();
  std::array<float, 3> position_mean, position_std;
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite((*pm)[k]) || !std::isfinite((*ps)[k]) || (*ps)[k] <= 0) {
      return Status::Corrupt(f->Context() + ": position standardization is not finite/positive");
    }
    position_mean[k] = (*pm)[k];
    position_std[k] = (*ps)[k];
  }
  std::array<double, canonical::kChannelCount> constant_values;
  for (int k = 0; k < canonical::kChannelCount; ++k) {
    if (!std::isfinite((*constants)[k])) return Status::Corrupt(f->Context() + ": constant channel is not finite");
    constant_values[k] = (*constants)[k];
  }
  return PoseClass{name, ry_center, ry_half_width, std::move(*scaler), std::move(channels), std::move(*angles),
                   std::move(*position), position_mean, position_std, constant_values};
}

}  // namespace

int AngleHiddenWidth(double lambda) {
  return std::max(1, static_cast<int>(std::lround(nsdm::kInputSize / (3.4 * lambda))));
}
int PositionHiddenWidth(double lambda) {
  return std::max(1, static_cast<int>(std::lround(keypoints::kInputSize / (0.8 * lambda))));
}
MlpBankShape AngleBankShape(int encoders, double lambda) {
  const int h = AngleHiddenWidth(lambda);
  return MlpBankShape{encoders, {nsdm::kInputSize, h, h, h, 2}};
}
MlpBankShape PositionBankShape(double lambda) {
  const int h = PositionHiddenWidth(lambda);
  return MlpBankShape{3, {keypoints::kInputSize, h, h, 1}};
}

void InputScaler::Apply(const float* in, float* out) const {
  for (int i = 0; i < nsdm::kInputSize; ++i) out[i] = (in[i] - mean[i]) * inv_std[i];
}

std::array<float, 3> EncodeRootTarget(const double* channels, float u_midhip, float v_midhip) {
  // Hip position channels are world coordinates (camera looking along +Z).
  const double xc = -channels[0], yc = -channels[1], zc = channels[2];
  return {static_cast<float>(xc / zc - u_midhip), static_cast<float>(yc / zc - v_midhip),
          static_cast<float>(1000.0 / zc)};
}

void DecodeRootTarget(const float* target, float u_midhip, float v_midhip, double* channels) {
  const double inverse_depth = std::clamp(static_cast<double>(target[2]), kMinInverseDepth, kMaxInverseDepth);
  const double zc = 1000.0 / inverse_depth;
  channels[0] = -(u_midhip + target[0]) * zc;
  channels[1] = -(v_midhip + target[1]) * zc;
  channels[2] = zc;
}

PoseModel::PoseModel(double lambda, OrientationModel orientation, std::vector<PoseClass> classes,
                     TrainingNotes notes)
    : lambda_(lambda), orientation_(std::move(orientation)), classes_(std::move(classes)), notes_(std::move(notes)) {}

int64_t PoseModel::ParameterCount() const {
  int64_t n = orientation_.heading.shape().ParameterCount();
  for (const PoseClass& c : classes_) n += c.angles.shape().ParameterCount() + c.position.shape().ParameterCount();
  return n;
}

Status PoseModel::Save(const std::string& directory) const {
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec) return Status::IoError(directory + ": cannot create directory");
  TensorFileWriter a;
  MOCAPNET_RETURN_IF_ERROR(AppendScaler(orientation_.scaler, &a));
  MOCAPNET_RETURN_IF_ERROR(AppendBank(orientation_.heading, "heading/", &a));
  MOCAPNET_RETURN_IF_ERROR(a.WriteFile(directory + "/A.mnt"));
  json manifest = {{"format", kFormat}, {"version", kModelVersion}, {"lambda", lambda_},
                   {"armature", {{"name", kArmatureName}, {"channels", canonical::kChannelCount}}},
                   {"input_size", nsdm::kInputSize}};
  json names = json::array();
  for (int c = 0; c < canonical::kChannelCount; ++c) names.push_back(CanonicalArmature().ChannelName(c));
  manifest["armature"]["channel_names"] = names;
  manifest["orientation"] = FileEntry(directory, "A.mnt");
  manifest["orientation"]["lambda"] = kOrientationLambda;
  manifest["orientation"]["network"] = ShapeJson(orientation_.heading.shape());
  manifest["classes"] = json::array();
  for (const PoseClass& c : classes_) {
    const std::string file = c.name + ".mnt";
    MOCAPNET_RETURN_IF_ERROR(SaveClass(c, directory + "/" + file));
    json e = FileEntry(directory, file);
    e["name"] = c.name;
    e["ry_center"] = c.ry_center;
    e["ry_half_width"] = c.ry_half_width;
    e["angle_encoders"] = c.angle_channels.size();
    e["angles"] = ShapeJson(c.angles.shape());
    e["position"] = ShapeJson(c.position.shape());
    manifest["classes"].push_back(e);
  }
  json notes = json::parse(notes_.json, nullptr, false);
  manifest["training"] = notes.is_discarded() ? json::object() : notes;
  manifest["parameters"] = ParameterCount();
  return WriteFileAtomically(directory + "/manifest.json", manifest.dump(2) + "\n");
}

Result<std::shared_ptr<const PoseModel>> PoseModel::Load(const std::string& directory, WeightKind weights) {
  const std::string manifest_path = directory + "/manifest.json";
  Result<std::string> text = ReadWholeFile(manifest_path);
  if (!text.ok()) return text.status();
  Result<json> parsed = ParseJson(*text, manifest_path);
  if (!parsed.ok()) return Status::Corrupt(parsed.status().message());
  const json& m = *parsed;
  if (!m.is_object()) return Status::Corrupt(manifest_path + ": not a JSON object");
  if (!HasString(m, "format", kFormat)) return Status::Corrupt(manifest_path + ": not a mocapnet model manifest");
  if (!m.contains("version") || IntegerIn(m["version"], kModelVersion, kModelVersion) == std::nullopt) {
    return Status::Corrupt(manifest_path + ": unsupported model version");
  }
  if (!m.contains("lambda") || !m["lambda"].is_number() || !(m["lambda"].get<double>() > 0.05) ||
      !(m["lambda"].get<double>() < 100)) {
    return Status::Corrupt(manifest_path + ": lambda missing or out of range");
  }
  const double lambda = m["lambda"].get<double>();
  const json& arm = m.value("armature", json::object());
  if (!arm.is_object() || !HasString(arm, "name", kArmatureName) || !arm.contains("channel_names") ||
      !arm["channel_names"].is_array() || arm["channel_names"].size() != canonical::kChannelCount) {
    return Status::Corrupt(manifest_path + ": the model targets another armature than " + kArmatureName);
  }
  for (int c = 0; c < canonical::kChannelCount; ++c) {
    if (arm["channel_names"][c] != CanonicalArmature().ChannelName(c)) {
      return Status::Corrupt(manifest_path + ": channel " + std::to_string(c) + " is not " +
                             CanonicalArmature().ChannelName(c));
    }
  }
  if (!m.contains("orientation") || !m.contains("classes") || !m["classes"].is_array() || m["classes"].empty()) {
    return Status::Corrupt(manifest_path + ": needs an orientation network and at least one class");
  }
  Result<TensorFile> a = ReadListed(directory, m["orientation"]);
  if (!a.ok()) return a.status();
  Result<MlpBankShape> heading_shape = ShapeFrom(m["orientation"].value("network", json()), manifest_path);
  if (!heading_shape.ok()) return heading_shape.status();
  if (!(*heading_shape == AngleBankShape(1, kOrientationLambda))) {
    return Status::Corrupt(manifest_path + ": orientation network is not " + AngleBankShape(1, kOrientationLambda).ToString());
  }
  Result<InputScaler> a_scaler = ReadScaler(*a);
  if (!a_scaler.ok()) return a_scaler.status();
  Result<MlpBank> heading = ReadBank(*a, "heading/", *heading_shape, weights);
  if (!heading.ok()) return heading.status();
  std::vector<PoseClass> classes;
  for (const json& entry : m["classes"]) {
    Result<PoseClass> c = LoadClass(directory, entry, lambda, weights);
    if (!c.ok()) return c.status();
    classes.push_back(std::move(*c));
  }
  TrainingNotes notes{m.contains("training") ? m["training"].dump() : "{}"};
  return std::shared_ptr<const PoseModel>(std::make_shared<PoseModel>(
      lambda, OrientationModel{std::move(*a_scaler), std::move(*heading)}, std::move(classes), std::move(notes)));
}

namespace {
// |a - b| on the circle, in [0, 180].
double CircleDistance(double a, double b) { return std::fabs(std::remainder(a - b, 360.0)); }
}  // namespace

double PoseClass::DegreesOutside(double ry_degrees) const {
  return std::max(0.0, CircleDistance(ry_degrees, ry_center) - ry_half_width);
}

int PoseModel::ClassOfHeading(double ry_degrees) const {
  int best = 0;
  double best_distance = 1e9;
  for (size_t k = 0; k < classes_.size(); ++k) {
    const double d = CircleDistance(ry_degrees, classes_[k].ry_center);
    if (d < best_distance) {
      best_distance = d;
      best = static_cast<int>(k);
    }
  }
  return best;
}

}  // namespace mocapnet
