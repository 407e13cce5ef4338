#include "mocapnet/offline/early_stopping.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <string>

namespace mocapnet::offline {

EarlyStopping::EarlyStopping(int num_encoders, Options options)
    : options_(options),
      best_(std::max(num_encoders, 0), std::numeric_limits<double>::infinity()),
      reference_(std::max(num_encoders, 0), std::numeric_limits<double>::infinity()),
      best_epoch_(std::max(num_encoders, 0), -1),
      wait_(std::max(num_encoders, 0), 0),
      improved_(std::max(num_encoders, 0), 0),
      stopped_(std::max(num_encoders, 0), 0) {}

Status EarlyStopping::Update(std::span<const float> losses) {
  if (losses.size() != best_.size()) {
    return Status::InvalidArgument("EarlyStopping::Update: " + std::to_string(losses.size()) +
                                   " losses for " + std::to_string(best_.size()) + " encoders");
  }
  for (size_t e = 0; e < best_.size(); ++e) {
    improved_[e] = 0;
    if (stopped_[e]) continue;
    const double loss = losses[e];
    if (loss < best_[e]) {  // false for NaN
      best_[e] = loss;
      best_epoch_[e] = epochs_;
      improved_[e] = 1;
    }
    const double bar = std::isinf(reference_[e])
                           ? reference_[e]
                           : (options_.relative ? reference_[e] * (1.0 - options_.min_delta)
                                                : reference_[e] - options_.min_delta);
    if (loss < bar) {
      reference_[e] = loss;
      wait_[e] = 0;
    } else if (++wait_[e] >= options_.patience) {
      stopped_[e] = 1;
    }
  }
  ++epochs_;
  return Status::Ok();
}

bool EarlyStopping::all_stopped() const {
  return std::all_of(stopped_.begin(), stopped_.end(), [](uint8_t s) { return s != 0; });
}

Status EarlyStopping::AppendTo(TensorFileWriter* writer, std::string_view prefix) const {
  if (writer == nullptr) return Status::InvalidArgument("EarlyStopping::AppendTo: null writer");
  const std::string p = std::string(prefix) + "early_stopping.";
  const int64_t E = num_encoders();
  const std::vector<int64_t> config = {std::bit_cast<int64_t>(options_.min_delta),
                                       options_.patience, options_.relative ? 1 : 0, epochs_};
  std::vector<int64_t> best(E), ref(E);
  std::vector<int32_t> improved(E), stopped(E);
  for (int64_t e = 0; e < E; ++e) {
    best[e] = std::bit_cast<int64_t>(best_[e]);
    ref[e] = std::bit_cast<int64_t>(reference_[e]);
    improved[e] = improved_[e];
    stopped[e] = stopped_[e];
  }
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt64(p + "config", {4}, config));
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt64(p + "best_bits", {E}, best));
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt64(p + "reference_bits", {E}, ref));
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt32(p + "best_epoch", {E}, best_epoch_));
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt32(p + "wait", {E}, wait_));
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt32(p + "improved", {E}, improved));
  MOCAPNET_RETURN_IF_ERROR(writer->AddInt32(p + "stopped", {E}, stopped));
  return Status::Ok();
}

Result<EarlyStopping> EarlyStopping::FromTensorFile(const TensorFile& file,
                                                    std::string_view prefix) {
  const std::string p = std::string(prefix) + "early_stopping.";
  Result<std::span<const int64_t>> config = file.Int64(p + "config", {4});
  if (!config.ok()) return config.status();
  Result<std::span<const int64_t>> best = file.Int64(p + "best_bits");
  if (!best.ok()) return best.status();
  const int64_t E = static_cast<int64_t>(best->size());
  Options o;
  o.min_delta = std::bit_cast<double>((*config)[0]);
  o.patience = static_cast<int>((*config)[1]);
  o.relative = (*config)[2] != 0;
  EarlyStopping es(static_cast<int>(E), o);
  es.epochs_ = static_cast<int>((*config)[3]);
  Result<std::span<const int64_t>> ref = file.Int64(p + "reference_bits", {E});
  if (!ref.ok()) return ref.status();
  Result<std::span<const int32_t>> best_epoch = file.Int32(p + "best_epoch", {E});
  if (!best_epoch.ok()) return best_epoch.status();
  Result<std::span<const int32_t>> wait = file.Int32(p + "wait", {E});
  if (!wait.ok()) return wait.status();
  Result<std::span<const int32_t>> improved = file.Int32(p + "improved", {E});
  if (!improved.ok()) return improved.status();
  Result<std::span<const int32_t>> stopped = file.Int32(p + "stopped", {E});
  if (!stopped.ok()) return stopped.status();
  for (int64_t e = 0; e < E; ++e) {
    es.best_[e] = std::bit_cast<double>((*best)[e]);
    es.reference_[e] = std::bit_cast<double>((*ref)[e]);
    es.best_epoch_[e] = (*best_epoch)[e];
    es.wait_[e] = (*wait)[e];
    es.improved_[e] = (*improved)[e] != 0;
    es.stopped_[e] = (*stopped)[e] != 0;
  }
  return es;
}

}  // namespace mocapnet::offline
