#include "mocapnet/offline/ensemble_trainer.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>

#include "mocapnet/tensor_file.h"

namespace mocapnet {

namespace {

using offline::EarlyStopping;
using offline::MlpTrainer;
using Clock = std::chrono::steady_clock;

constexpr double kRadians = M_PI / 180.0;
constexpr std::uint64_t kStatisticsEpoch = 1ull << 40;  // never a training epoch
constexpr int kChunk = 8192;                            // samples generated at once
constexpr int kRawOffset = nsdm::kFeatureSize;
constexpr int kMidHipU = kRawOffset + 3 * keypoints::kMidHip;

int RootChannel(ChannelType t) { return CanonicalArmature().FindChannel(0, t); }

// One network group: the orientation encoder or a pose class.
struct Group {
  std::string name;
  OrientationClass orientation;
  bool heading_only = false;  // class A
  std::vector<int> channels;  // encoded angle channels
  double lambda = 1.0;
  int outputs = 2;            // per angle encoder: 2 = (sin, cos), 1 = degrees / 180
};

struct Stats {
  InputScaler scaler;
  std::array<float, 3> position_mean{}, position_std{1, 1, 1};
  std::array<double, canonical::kChannelCount> channel_mean{};
};

// Network-ready data for n samples, column-major (one column per sample).
struct Encoded {
  int n = 0;
  std::vector<float> x, raw, y_angles, y_position;
};

void EncodeSamples(const float* inputs, const double* targets, int n, const Group& g, const Stats& s,
                   Encoded* out) {
  const int d = nsdm::kInputSize, e = static_cast<int>(g.channels.size()), w = g.outputs * e;
  out->n = n;
  out->x.resize(static_cast<size_t>(n) * d);
  out->raw.resize(static_cast<size_t>(n) * keypoints::kInputSize);
  out->y_angles.resize(static_cast<size_t>(n) * w);
  out->y_position.resize(static_cast<size_t>(n) * 3);
  for (int i = 0; i < n; ++i) {
    const float* in = inputs + static_cast<size_t>(i) * d;
    const double* t = targets + static_cast<size_t>(i) * canonical::kChannelCount;
    float* x = out->x.data() + static_cast<size_t>(i) * d;
    s.scaler.Apply(in, x);
    std::copy_n(x + kRawOffset, keypoints::kInputSize, out->raw.data() + static_cast<size_t>(i) * keypoints::kInputSize);
    float* y = out->y_angles.data() + static_cast<size_t>(i) * w;
    for (int q = 0; q < e; ++q) {
      const double a = t[g.channels[q]] * kRadians;
      if (g.outputs == 1) {
        y[q] = static_cast<float>(WrapDegrees(t[g.channels[q]]) / 180.0);
      } else {
        y[2 * q] = static_cast<float>(std::sin(a));
        y[2 * q + 1] = static_cast<float>(std::cos(a));
      }
    }
    const std::array<float, 3> p = EncodeRootTarget(t, in[kMidHipU], in[kMidHipU + 1]);
    for (int k = 0; k < 3; ++k) out->y_position[3 * i + k] = (p[k] - s.position_mean[k]) / s.position_std[k];
  }
}

Stats ComputeStats(const SampleGenerator& gen, int count) {
  std::vector<float> in(static_cast<size_t>(count) * nsdm::kInputSize);
  std::vector<double> t(static_cast<size_t>(count) * canonical::kChannelCount);
  const int n = static_cast<int>(gen.GenerateBatch(kStatisticsEpoch, 0, count, in.data(), t.data(), 2));
  Stats s;
  s.scaler.mean.assign(nsdm::kInputSize, 0.0f);
  s.scaler.inv_std.assign(nsdm::kInputSize, 1.0f);
  for (int f = 0; f < nsdm::kInputSize; ++f) {
    double sum = 0, sq = 0;
    for (int i = 0; i < n; ++i) {
      const double v = in[static_cast<size_t>(i) * nsdm::kInputSize + f];
      sum += v;
      sq += v * v;
    }
    const double mean = sum / n, var = std::max(0.0, sq / n - mean * mean);
    s.scaler.mean[f] = static_cast<float>(mean);
    // Inputs that never vary (e.g. an always-hidden point) are only centred.
    s.scaler.inv_std[f] = var > 1e-8 ? static_cast<float>(1.0 / std::sqrt(var)) : 1.0f;
  }
  std::array<double, 3> sum{}, sq{};
  for (int i = 0; i < n; ++i) {
    const float* row = in.data() + static_cast<size_t>(i) * nsdm::kInputSize;
    const std::array<float, 3> p =
        EncodeRootTarget(t.data() + static_cast<size_t>(i) * canonical::kChannelCount, row[kMidHipU], row[kMidHipU + 1]);
    for (int k = 0; k < 3; ++k) {
      sum[k] += p[k];
      sq[k] += static_cast<double>(p[k]) * p[k];
    }
    for (int c = 0; c < canonical::kChannelCount; ++c) s.channel_mean[c] += t[static_cast<size_t>(i) * canonical::kChannelCount + c] / n;
  }
  for (int k = 0; k < 3; ++k) {
    const double mean = sum[k] / n, var = std::max(0.0, sq[k] / n - mean * mean);
    s.position_mean[k] = static_cast<float>(mean);
    s.position_std[k] = static_cast<float>(std::max(1e-6, std::sqrt(var)));
  }
  return s;
}

Encoded GenerateEncoded(const SampleGenerator& gen, std::uint64_t epoch, std::int64_t first, int count, const Group& g,
                        const Stats& s) {
  std::vector<float> in(static_cast<size_t>(count) * nsdm::kInputSize);
  std::vector<double> t(static_cast<size_t>(count) * canonical::kChannelCount);
  const int n = static_cast<int>(gen.GenerateBatch(epoch, first, count, in.data(), t.data(), 2));
  Encoded e;
  EncodeSamples(in.data(), t.data(), n, g, s, &e);
  return e;
}

// Mean absolute angle error (degrees), wrap-aware, of (sin, cos) pairs or
// (outputs == 1) of degrees / 180.
double MeanAngleErrorDegrees(const std::vector<float>& predicted, const std::vector<float>& truth, int outputs) {
  double sum = 0;
  if (outputs == 1) {
    for (size_t k = 0; k < truth.size(); ++k) sum += std::fabs(std::remainder(180.0 * (predicted[k] - truth[k]), 360.0));
    return truth.empty() ? 0.0 : sum / truth.size();
  }
  const size_t pairs = truth.size() / 2;
  for (size_t k = 0; k < pairs; ++k) {
    const double p = std::atan2(predicted[2 * k], predicted[2 * k + 1]);
    const double t = std::atan2(truth[2 * k], truth[2 * k + 1]);
    sum += std::fabs(std::remainder(p - t, 2 * M_PI));
  }
  return pairs ? sum / pairs / kRadians : 0.0;
}

double Mean(const std::vector<float>& v) {
  double s = 0;
  for (float x : v) s += x;
  return v.empty() ? 0.0 : s / v.size();
}

// The trainers and stopping state of one group, with checkpoint files.
struct GroupTraining {
  MlpTrainer angles;
  std::optional<MlpTrainer> position;
  EarlyStopping angle_stop, position_stop;
  int epoch = 0;
  double seconds = 0;
  bool finished = false;
  // Learning-rate schedule: halve (lr_plateau_factor) after
  // lr_plateau_epochs epochs without a 1 % drop of the mean validation loss.
  float learning_rate = 0;
  double best_validation = 1e30, last_validation = 0;
  int plateau = 0;
  // MotionFingerprint of the run: a checkpoint resumes only the same motion.
  uint32_t motion_crc = 0;
};

// Identifies the training and validation motion (files, stride, split).
// Without it a run on a grown split would silently resume the old data's
// checkpoint.
uint32_t MotionFingerprint(const PoseLibrary& train, const PoseLibrary& validation) {
  const uint32_t crc = Crc32c(train.poses.data(), sizeof(double) * train.poses.size());
  return Crc32c(validation.poses.data(), sizeof(double) * validation.poses.size(), crc);
}

void ScheduleLearningRate(const EnsembleTrainingOptions& o, GroupTraining* t, std::string* note) {
  if (o.lr_plateau_factor >= 1.0) return;
  if (t->last_validation < 0.99 * t->best_validation) {
    t->best_validation = t->last_validation;
    t->plateau = 0;
    return;
  }
  if (++t->plateau < o.lr_plateau_epochs) return;
  t->plateau = 0;
  const float floor = o.optimizer.learning_rate / 64.0f;
  const float next = std::max(floor, static_cast<float>(t->learning_rate * o.lr_plateau_factor));
  if (next >= t->learning_rate) return;
  t->learning_rate = next;
  // Cannot be refused (next >= floor > 0, finite): a failure is a bug.
  Status set = t->angles.set_learning_rate(next);
  if (set.ok() && t->position) set = t->position->set_learning_rate(next);
  if (!set.ok()) {
    std::fprintf(stderr, "ScheduleLearningRate: %s\n", set.ToString().c_str());
    std::abort();
  }
  char text[64];
  std::snprintf(text, sizeof text, ", learning rate now %.3g", next);
  *note = text;
}

std::string StatePath(const std::string& dir, const std::string& group, const char* what) {
  return dir + "/" + group + "." + what + ".mnt";
}

Status SaveCheckpoint(const std::string& dir, const Group& g, const GroupTraining& t) {
  if (dir.empty()) return Status::Ok();
  MOCAPNET_RETURN_IF_ERROR(t.angles.SaveState(StatePath(dir, g.name, "angles")));
  if (t.position) MOCAPNET_RETURN_IF_ERROR(t.position->SaveState(StatePath(dir, g.name, "position")));
  TensorFileWriter meta;
  MOCAPNET_RETURN_IF_ERROR(meta.AddInt64("motion_crc32c", {1}, std::vector<int64_t>{t.motion_crc}));
  MOCAPNET_RETURN_IF_ERROR(meta.AddInt64("epoch", {1}, std::vector<int64_t>{t.epoch}));
  MOCAPNET_RETURN_IF_ERROR(meta.AddInt64("milliseconds", {1}, std::vector<int64_t>{static_cast<int64_t>(t.seconds * 1000)}));
  MOCAPNET_RETURN_IF_ERROR(meta.AddInt64("finished", {1}, std::vector<int64_t>{t.finished ? 1 : 0}));
  MOCAPNET_RETURN_IF_ERROR(meta.AddInt64("plateau", {1}, std::vector<int64_t>{t.plateau}));
  MOCAPNET_RETURN_IF_ERROR(meta.AddFloat32("schedule", {2}, std::vector<float>{t.learning_rate, static_cast<float>(t.best_validation)}));
  MOCAPNET_RETURN_IF_ERROR(t.angle_stop.AppendTo(&meta, "angles."));
  MOCAPNET_RETURN_IF_ERROR(t.position_stop.AppendTo(&meta, "position."));
  return meta.WriteFile(StatePath(dir, g.name, "meta"));
}

// Loads a checkpoint if there is one; returns false if there is none.
Result<bool> LoadCheckpoint(const std::string& dir, const Group& g, GroupTraining* t) {
  if (dir.empty() || !std::filesystem::exists(StatePath(dir, g.name, "meta"))) return false;
  Result<TensorFile> meta = TensorFile::ReadFile(StatePath(dir, g.name, "meta"));
  if (!meta.ok()) return meta.status();
  Result<std::span<const int64_t>> motion = meta->Int64("motion_crc32c", {1});
  if (!motion.ok() || (*motion)[0] != t->motion_crc) {
    return Status::InvalidArgument(StatePath(dir, g.name, "meta") +
                                   ": this checkpoint was trained on other motion (other files, stride or split) or "
                                   "by an older trainer; delete it or give another --checkpoints folder");
  }
  Result<std::span<const int64_t>> epoch = meta->Int64("epoch", {1});
  Result<std::span<const int64_t>> ms = meta->Int64("milliseconds", {1});
  Result<std::span<const int64_t>> finished = meta->Int64("finished", {1});
  for (const Status& s : {epoch.status(), ms.status(), finished.status()}) MOCAPNET_RETURN_IF_ERROR(s);
  Result<std::span<const int64_t>> plateau = meta->Int64("plateau", {1});
  Result<std::span<const float>> schedule = meta->Float32("schedule", {2});
  MOCAPNET_RETURN_IF_ERROR(plateau.status());
  MOCAPNET_RETURN_IF_ERROR(schedule.status());
  Result<EarlyStopping> as = EarlyStopping::FromTensorFile(*meta, "angles.");
  if (!as.ok()) return as.status();
  Result<EarlyStopping> ps = EarlyStopping::FromTensorFile(*meta, "position.");
  if (!ps.ok()) return ps.status();
  MOCAPNET_RETURN_IF_ERROR(t->angles.LoadState(StatePath(dir, g.name, "angles")));
  if (t->position) MOCAPNET_RETURN_IF_ERROR(t->position->LoadState(StatePath(dir, g.name, "position")));
  t->epoch = static_cast<int>((*epoch)[0]);
  t->seconds = (*ms)[0] / 1000.0;
  t->finished = (*finished)[0] != 0;
  t->plateau = static_cast<int>((*plateau)[0]);
  t->learning_rate = (*schedule)[0];
  t->best_validation = (*schedule)[1];
  MOCAPNET_RETURN_IF_ERROR(t->angles.set_learning_rate(t->learning_rate));
  if (t->position) MOCAPNET_RETURN_IF_ERROR(t->position->set_learning_rate(t->learning_rate));
  t->angle_stop = std::move(*as);
  t->position_stop = std::move(*ps);
  return true;
}

Status TrainOneBatchSet(const Encoded& data, int batch, GroupTraining* t, const Group& g, double* loss_sum,
                        int* loss_count) {
  const int w = g.outputs * static_cast<int>(g.channels.size());
  std::vector<float> losses;
  for (int first = 0; first + batch <= data.n; first += batch) {
    const size_t col = static_cast<size_t>(first);
    MOCAPNET_RETURN_IF_ERROR(t->angles.TrainBatch({data.x.data() + col * nsdm::kInputSize, nsdm::kInputSize, batch},
                                                  {data.y_angles.data() + col * w, w, batch}, &losses));
    for (float l : losses) {
      if (std::isfinite(l)) {
        *loss_sum += l;
        ++*loss_count;
      }
    }
    if (t->position) {
      MOCAPNET_RETURN_IF_ERROR(t->position->TrainBatch({data.raw.data() + col * keypoints::kInputSize, keypoints::kInputSize, batch},
                                                       {data.y_position.data() + col * 3, 3, batch}, nullptr));
    }
  }
  return Status::Ok();
}

// Validation: updates early stopping, snapshots improved encoders, freezes
// stopped ones, and describes the epoch.
Result<std::string> Validate(const Encoded& val, const Group& g, GroupTraining* t) {
  const int e = static_cast<int>(g.channels.size()), w = g.outputs * e;
  std::vector<float> mse;
  MOCAPNET_RETURN_IF_ERROR(t->angles.Evaluate({val.x.data(), nsdm::kInputSize, val.n}, {val.y_angles.data(), w, val.n}, &mse));
  MOCAPNET_RETURN_IF_ERROR(t->angle_stop.Update(mse));
  t->last_validation = Mean(mse);
  for (int q = 0; q < e; ++q) {
    if (t->angle_stop.improved(q)) MOCAPNET_RETURN_IF_ERROR(t->angles.SnapshotBest(q));
    if (t->angle_stop.stopped(q)) MOCAPNET_RETURN_IF_ERROR(t->angles.SetActive(q, false));
  }
  std::vector<float> predicted(val.y_angles.size());
  MOCAPNET_RETURN_IF_ERROR(t->angles.Predict({val.x.data(), nsdm::kInputSize, val.n}, {predicted.data(), w, val.n}));
  char line[256];
  int n = std::snprintf(line, sizeof line, "val mse %.4f, angle error %.2f deg", Mean(mse),
                        MeanAngleErrorDegrees(predicted, val.y_angles, g.outputs));
  if (g.heading_only) {
    int right = 0;
    for (int i = 0; i < val.n; ++i) {
      const double p = std::atan2(predicted[2 * i], predicted[2 * i + 1]) / kRadians;
      const double truth = std::atan2(val.y_angles[2 * i], val.y_angles[2 * i + 1]) / kRadians;
      right += SectorOf(p, 2) == SectorOf(truth, 2);
    }
    n += std::snprintf(line + n, sizeof line - n, ", front/back right %.1f%%", 100.0 * right / std::max(1, val.n));
  }
  if (t->position) {
    std::vector<float> pos;
    MOCAPNET_RETURN_IF_ERROR(t->position->Evaluate({val.raw.data(), keypoints::kInputSize, val.n}, {val.y_position.data(), 3, val.n}, &pos));
    MOCAPNET_RETURN_IF_ERROR(t->position_stop.Update(pos));
    for (int k = 0; k < 3; ++k) {
      if (t->position_stop.improved(k)) MOCAPNET_RETURN_IF_ERROR(t->position->SnapshotBest(k));
      if (t->position_stop.stopped(k)) MOCAPNET_RETURN_IF_ERROR(t->position->SetActive(k, false));
    }
    std::snprintf(line + n, sizeof line - n, ", root mse %.4f", Mean(pos));
  }
  return std::string(line);
}

struct TrainedGroup {
  Stats stats;
  MlpBank angles;
  std::optional<MlpBank> position;
  MlpBankParameters angle_params, position_params;
  std::string summary;  // JSON: epochs, minutes of training, samples/s, final validation
};

// `init` (fine-tuning) gives the group's starting weights and its input
// statistics, which must stay those the weights were trained with; `warm`
// gives starting weights only (the neighbouring class, same statistics).
Result<TrainedGroup> TrainGroup(const Group& g, const PoseLibrary& train, const PoseLibrary& validation,
                                const EnsembleTrainingOptions& o, double budget_minutes,
                                const TrainedGroup* warm, const TrainedGroup* init) {
  std::uint64_t salt = 1469598103934665603ull;  // FNV-1a of the group name: stable everywhere
  for (char ch : g.name) salt = (salt ^ static_cast<unsigned char>(ch)) * 1099511628211ull;
  SampleGenerator gen(&train, o.generator, g.orientation, salt);
  GeneratorOptions val_options = o.generator;
  val_options.seed = o.generator.seed + 1000003;
  SampleGenerator val_gen(&validation, val_options, g.orientation, salt);
  if (init) warm = init;
  const Stats stats = init ? init->stats : ComputeStats(gen, o.statistics_samples);
  const Encoded val = GenerateEncoded(val_gen, 0, 0, o.validation_samples, g, stats);

  offline::TrainerOptions topt = o.optimizer;
  topt.seed = o.generator.seed ^ salt;
  const int e = static_cast<int>(g.channels.size());
  MlpBankShape angle_shape = AngleBankShape(e, g.lambda);
  angle_shape.widths.back() = g.outputs;
  Result<MlpTrainer> angles = MlpTrainer::Create(angle_shape, topt);
  if (!angles.ok()) return angles.status();
  GroupTraining t{std::move(*angles), std::nullopt, EarlyStopping(e, o.early_stopping),
                  EarlyStopping(3, o.early_stopping)};
  t.learning_rate = o.optimizer.learning_rate;
  t.motion_crc = MotionFingerprint(train, validation);
  if (!g.heading_only) {
    Result<MlpTrainer> position = MlpTrainer::Create(PositionBankShape(g.lambda), topt);
    if (!position.ok()) return position.status();
    t.position.emplace(std::move(*position));
  }
  Result<bool> resumed = LoadCheckpoint(o.checkpoint_dir, g, &t);
  if (!resumed.ok()) return resumed.status();
  if (init && init->angle_params.shape != t.angles.shape()) {
    return Status::InvalidArgument(o.init_from + ": class " + g.name + " has encoders " +
                                   init->angle_params.shape.ToString() + ", this run trains " +
                                   t.angles.shape().ToString() + " (another lambda or other channels)");
  }
  if (!*resumed && warm && warm->angle_params.shape == t.angles.shape()) {
    MOCAPNET_RETURN_IF_ERROR(t.angles.SetParameters(warm->angle_params));
    if (t.position) MOCAPNET_RETURN_IF_ERROR(t.position->SetParameters(warm->position_params));
  }
  const std::int64_t epoch_samples = o.samples_per_epoch > 0 ? o.samples_per_epoch : gen.epoch_size();
  auto say = [&](const std::string& line) {
    if (o.progress) o.progress(line);
  };
  say(g.name + ": " + std::to_string(e) + " angle encoders " + t.angles.shape().ToString() + ", " +
      std::to_string(train.pose_count()) + " training poses, " + std::to_string(epoch_samples) + " samples/epoch" +
      (*resumed ? ", resumed at epoch " + std::to_string(t.epoch) : ""));

  // `finished` records early stopping only, so a resumed run with a larger
  // epoch or time budget goes on.
  while (!t.finished && t.epoch < o.max_epochs && t.seconds < budget_minutes * 60.0) {
    const Clock::time_point start = Clock::now();
    double loss_sum = 0;
    int loss_count = 0, trained = 0;
    bool out_of_time = false;
    for (std::int64_t first = 0; first < epoch_samples && !out_of_time; first += kChunk) {
      const int count = static_cast<int>(std::min<std::int64_t>(kChunk, epoch_samples - first));
      const Encoded data = GenerateEncoded(gen, t.epoch, first, count, g, stats);
      MOCAPNET_RETURN_IF_ERROR(TrainOneBatchSet(data, o.batch, &t, g, &loss_sum, &loss_count));
      trained += data.n;
      const double elapsed = t.seconds + std::chrono::duration<double>(Clock::now() - start).count();
      out_of_time = elapsed > budget_minutes * 60.0;
    }
    const double epoch_seconds = std::chrono::duration<double>(Clock::now() - start).count();
    t.seconds += epoch_seconds;
    ++t.epoch;
    Result<std::string> report = Validate(val, g, &t);
    if (!report.ok()) return report.status();
    t.finished = t.angle_stop.all_stopped();
    std::string schedule_note;
    ScheduleLearningRate(o, &t, &schedule_note);
    const bool last = t.finished || out_of_time || t.epoch >= o.max_epochs;
    char line[512];
    // ETA: the sooner of the time budget and the remaining epochs at this pace.
    const double eta = last ? 0.0
                                  : std::min(budget_minutes * 60.0 - t.seconds, (o.max_epochs - t.epoch) * epoch_seconds);
    std::snprintf(line, sizeof line, "%s epoch %d: train mse %.4f, %s, %.0f samples/s, %.1f of %.1f min, ETA %.1f min%s",
                  g.name.c_str(), t.epoch, loss_count ? loss_sum / loss_count : 0.0, report->c_str(),
                  trained / std::max(1e-9, epoch_seconds), t.seconds / 60.0, budget_minutes,
                  std::max(0.0, eta) / 60.0, last ? " (done)" : schedule_note.c_str());
    say(line);
    MOCAPNET_RETURN_IF_ERROR(SaveCheckpoint(o.checkpoint_dir, g, t));
  }
  for (int q = 0; q < e; ++q) {
    if (t.angles.has_best(q)) MOCAPNET_RETURN_IF_ERROR(t.angles.RestoreBest(q));
  }
  Result<MlpBank> angle_bank = MlpBank::Create(t.angles.parameters());
  if (!angle_bank.ok()) return angle_bank.status();
  // The validation loss of the weights kept (the best per encoder).
  std::vector<float> best_mse;
  const int w = g.outputs * e;
  MOCAPNET_RETURN_IF_ERROR(t.angles.Evaluate({val.x.data(), nsdm::kInputSize, val.n}, {val.y_angles.data(), w, val.n}, &best_mse));
  t.last_validation = Mean(best_mse);
  t.finished = t.angle_stop.all_stopped();
  char summary[256];
  std::snprintf(summary, sizeof summary,
                "{\"epochs\": %d, \"training_minutes\": %.1f, \"final_learning_rate\": %g, "
                "\"validation_mse_kept_weights\": %.5f, \"all_encoders_early_stopped\": %s}",
                t.epoch, t.seconds / 60.0, t.learning_rate, t.last_validation, t.finished ? "true" : "false");
  TrainedGroup out{stats, std::move(*angle_bank), std::nullopt, t.angles.parameters(), {}, summary};
  if (t.position) {
    for (int k = 0; k < 3; ++k) {
      if (t.position->has_best(k)) MOCAPNET_RETURN_IF_ERROR(t.position->RestoreBest(k));
    }
    out.position_params = t.position->parameters();
    Result<MlpBank> bank = MlpBank::Create(out.position_params);
    if (!bank.ok()) return bank.status();
    out.position.emplace(std::move(*bank));
  }
  return out;
}

// A trained model's groups as starting points for fine-tuning: class A
// first, then the pose classes by name.
struct InitialGroups {
  std::optional<TrainedGroup> orientation;
  std::vector<std::pair<std::string, TrainedGroup>> classes;
  const TrainedGroup* Class(const std::string& name) const {
    for (const auto& [n, g] : classes) {
      if (n == name) return &g;
    }
    return nullptr;
  }
};

Result<InitialGroups> LoadInitialGroups(const std::string& directory) {
  InitialGroups out;
  if (directory.empty()) return out;
  Result<std::shared_ptr<const PoseModel>> model = PoseModel::Load(directory);
  if (!model.ok()) return model.status();
  const OrientationModel& a = (*model)->orientation();
  Result<MlpBank> heading = MlpBank::Create(a.heading.ExportParameters());
  if (!heading.ok()) return heading.status();
  out.orientation.emplace(TrainedGroup{Stats{a.scaler}, std::move(*heading), std::nullopt,
                                       a.heading.ExportParameters(), {}, ""});
  for (const PoseClass& c : (*model)->classes()) {
    Result<MlpBank> angles = MlpBank::Create(c.angles.ExportParameters());
    if (!angles.ok()) return angles.status();
    Stats stats{c.scaler, c.position_mean, c.position_std, c.constants};
    out.classes.emplace_back(c.name, TrainedGroup{stats, std::move(*angles), std::nullopt, c.angles.ExportParameters(),
                                                  c.position.ExportParameters(), ""});
  }
  return out;
}

// Class A: trained here, or taken from another model (it does not depend
// on lambda, so the shipped models share one).
Result<OrientationModel> TrainOrientation(const PoseLibrary& train, const PoseLibrary& validation,
                                          const EnsembleTrainingOptions& o, const InitialGroups& init,
                                          std::string* summary) {
  if (!o.orientation_from.empty()) {
    Result<std::shared_ptr<const PoseModel>> donor = PoseModel::Load(o.orientation_from);
    if (!donor.ok()) return donor.status();
    Result<MlpBank> heading = MlpBank::Create((*donor)->orientation().heading.ExportParameters());
    if (!heading.ok()) return heading.status();
    if (o.progress) o.progress("A: taken from " + o.orientation_from);
    *summary = "{\"taken_from\": \"" + o.orientation_from + "\"}";
    return OrientationModel{(*donor)->orientation().scaler, std::move(*heading)};
  }
  Group a{"A", ClassA(), true, {RootChannel(ChannelType::kYrotation)}, kOrientationLambda};
  const double budget = o.orientation_minutes >= 0 ? o.orientation_minutes : o.minutes_per_group;
  const TrainedGroup* start = init.orientation ? &*init.orientation : nullptr;
  Result<TrainedGroup> trained = TrainGroup(a, train, validation, o, budget, nullptr, start);
  if (!trained.ok()) return trained.status();
  *summary = trained->summary;
  return OrientationModel{trained->stats.scaler, std::move(trained->angles)};
}

}  // namespace

std::vector<int> VaryingChannels(const PoseLibrary& library, double min_std_degrees) {
  const Armature& a = CanonicalArmature();
  std::vector<int> out;
  for (int c = 0; c < a.channel_count(); ++c) {
    if (!IsRotation(a.channel_types[c])) continue;
    const bool root = a.channel_joints[c] == 0;
    const auto col = library.poses.col(c);
    const double mean = col.mean();
    const double std = std::sqrt((col.array() - mean).square().mean());
    if (root || std > min_std_degrees) out.push_back(c);
  }
  return out;
}

Result<std::shared_ptr<const PoseModel>> TrainPoseModel(const PoseLibrary& train, const PoseLibrary& validation,
                                                        const EnsembleTrainingOptions& o) {
  if (train.pose_count() == 0 || validation.pose_count() == 0) {
    return Status::InvalidArgument("training and validation motion must not be empty");
  }
  if (o.classes < 1 || o.classes > 12) return Status::InvalidArgument("classes must be 1..12");
  if (o.batch < 1) return Status::InvalidArgument("batch must be positive");
  MOCAPNET_RETURN_IF_ERROR(o.optimizer.Validate());
  if (!o.checkpoint_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(o.checkpoint_dir, ec);
    if (ec) return Status::IoError(o.checkpoint_dir + ": cannot create checkpoint directory");
  }
  const Clock::time_point start = Clock::now();
  const std::vector<int> channels = VaryingChannels(train, o.min_channel_std_degrees);

  std::string groups = "{\"A\": ";
  std::string summary;
  Result<InitialGroups> init = LoadInitialGroups(o.init_from);
  if (!init.ok()) return init.status();
  Result<OrientationModel> orientation = TrainOrientation(train, validation, o, *init, &summary);
  groups += summary;
  if (!orientation.ok()) return orientation.status();

  std::vector<PoseClass> classes;
  std::optional<TrainedGroup> previous;
  const int outputs = o.angle_encoding == AngleEncoding::kDegrees ? 1 : 2;
  for (const OrientationClass& oc : HeadingSectors(o.classes)) {
    Group g{oc.name, oc, false, channels, o.lambda, outputs};
    const TrainedGroup* start = init->Class(oc.name);
    if (!o.init_from.empty() && !start) {
      return Status::InvalidArgument(o.init_from + ": has no class " + oc.name + " (other --classes?)");
    }
    Result<TrainedGroup> trained = TrainGroup(g, train, validation, o, o.minutes_per_group,
                                              o.warm_start && previous ? &*previous : nullptr, start);
    if (!trained.ok()) return trained.status();
    groups += ", \"" + oc.name + "\": " + trained->summary;
    if (outputs != 2) continue;  // a measurement run: nothing to assemble
    PoseClass pc{oc.name, oc.ry_center, oc.ry_half_width, trained->stats.scaler, channels,
                 std::move(trained->angles), std::move(*trained->position), trained->stats.position_mean,
                 trained->stats.position_std, trained->stats.channel_mean};
    classes.push_back(std::move(pc));
    previous.emplace(std::move(*trained));
  }
  if (outputs != 2) return std::shared_ptr<const PoseModel>();
  groups += "}";
  char notes[512];
  std::snprintf(notes, sizeof notes,
                "{\"training_poses\": %d, \"validation_poses\": %d, \"batch\": %d, \"optimizer\": \"%s\", "
                "\"learning_rate\": %g, \"dropout\": %g, \"max_epochs\": %d, \"minutes_per_group\": %g, "
                "\"seed\": %llu, \"wall_minutes_this_run\": %.1f, \"groups\": ",
                train.pose_count(), validation.pose_count(), o.batch,
                o.optimizer.optimizer == offline::Optimizer::kAdam ? "adam" : "rmsprop", o.optimizer.learning_rate,
                o.optimizer.dropout_rate, o.max_epochs, o.minutes_per_group,
                static_cast<unsigned long long>(o.generator.seed),
                std::chrono::duration<double>(Clock::now() - start).count() / 60.0);
  return std::shared_ptr<const PoseModel>(std::make_shared<PoseModel>(
      o.lambda, std::move(*orientation), std::move(classes), TrainingNotes{std::string(notes) + groups + "}"}));
}

}  // namespace mocapnet
