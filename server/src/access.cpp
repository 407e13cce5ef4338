#include "access.h"

#include <cmath>
#include <fstream>
#include <sstream>

namespace mocapnet::server {

namespace {

constexpr size_t kMinKeyLength = 16;

// Constant-time for equal lengths, so a key cannot be guessed byte by byte
// from response times.
bool SameKey(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

Status AddKey(const std::string& key, const std::string& where, std::vector<std::string>* keys) {
  if (key.size() < kMinKeyLength) {
    return Status::InvalidArgument(where + ": API keys must have at least " + std::to_string(kMinKeyLength) +
                                   " characters");
  }
  keys->push_back(key);
  return Status::Ok();
}

}  // namespace

Result<AccessControl> AccessControl::Create(const AccessOptions& options) {
  AccessControl access;
  access.options_ = options;
  if (!options.keys_file.empty()) {
    std::ifstream in(options.keys_file);
    if (!in) return Status::NotFound(options.keys_file + ": cannot open the API key file");
    int number = 0;
    for (std::string line; std::getline(in, line);) {
      ++number;
      if (const size_t hash = line.find('#'); hash != std::string::npos) line.erase(hash);
      std::istringstream words(line);
      std::string key, extra;
      if (!(words >> key)) continue;
      const std::string where = options.keys_file + ":" + std::to_string(number);
      if (words >> extra) return Status::InvalidArgument(where + ": one key per line, without spaces");
      MOCAPNET_RETURN_IF_ERROR(AddKey(key, where, &access.keys_));
    }
  }
  std::string list = options.keys;
  for (char& c : list) c = c == ',' ? ' ' : c;
  std::istringstream words(list);
  int index = 0;
  for (std::string key; words >> key;) {
    MOCAPNET_RETURN_IF_ERROR(AddKey(key, "API key " + std::to_string(++index) + " of the list", &access.keys_));
  }
  if (!(options.rate_per_second >= 0) || options.burst < 1) {
    return Status::InvalidArgument("the rate limit must be >= 0 requests/s with a burst of at least 1");
  }
  return access;
}

Result<std::string> AccessControl::Authenticate(const std::string& presented, const std::string& address) const {
  if (keys_.empty()) return address;
  if (presented.empty()) return Status::InvalidArgument("an API key is required");
  int found = -1;
  for (size_t i = 0; i < keys_.size(); ++i) {
    if (SameKey(presented, keys_[i])) found = static_cast<int>(i);  // no early exit: same time for every key
  }
  if (found < 0) return Status::InvalidArgument("unknown API key");
  return "key#" + std::to_string(found + 1);
}

int AccessControl::Admit(const std::string& client) {
  if (options_.rate_per_second <= 0) return 0;
  const auto now = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(buckets_->mutex);
  std::map<std::string, Bucket>& by_client = buckets_->by_client;
  if (now - buckets_->last_sweep > std::chrono::minutes(1)) {
    for (auto it = by_client.begin(); it != by_client.end();) {
      it = now - it->second.last > std::chrono::minutes(1) ? by_client.erase(it) : std::next(it);
    }
    buckets_->last_sweep = now;
  }
  auto [it, fresh] = by_client.try_emplace(client, Bucket{static_cast<double>(options_.burst), now});
  Bucket& b = it->second;
  if (!fresh) {
    const double seconds = std::chrono::duration<double>(now - b.last).count();
    b.tokens = std::min<double>(options_.burst, b.tokens + seconds * options_.rate_per_second);
    b.last = now;
  }
  if (b.tokens >= 1) {
    b.tokens -= 1;
    return 0;
  }
  return std::max(1, static_cast<int>(std::ceil((1 - b.tokens) / options_.rate_per_second)));
}

}  // namespace mocapnet::server
