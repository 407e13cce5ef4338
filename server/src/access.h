// AccessControl: optional API keys and per-client request rates.
//
// Keys: when any are configured, every request except the probes
// (/healthz, /readyz) must present one: HTTP as "Authorization: Bearer
// <key>", ZeroMQ as a "key" field in the message. A missing or unknown key
// gets 401 unauthorized. Keys are compared in constant time and never
// logged; a client is named by the index of its key ("key#2"), or, without
// keys, by its address ("127.0.0.1").
//
// Rates: with rate_per_second > 0, each client has a token bucket of
// `burst` requests refilled at rate_per_second; a request finding it empty
// gets 429 rate_limited with the seconds until a token is back (HTTP
// Retry-After). Buckets of clients idle for a minute are dropped, so the
// table stays bounded by the clients active recently.
//
// Thread safety: every method may be called from any thread.
#pragma once

#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "mocapnet/server/server.h"
#include "mocapnet/status.h"

namespace mocapnet::server {


class AccessControl {
 public:
  // Reads the keys; errors name the file and line (a key shorter than 16
  // characters, or with spaces, is refused).
  static Result<AccessControl> Create(const AccessOptions& options);

  bool keys_required() const { return !keys_.empty(); }

  // The client's name if `presented` is acceptable (any value when no keys
  // are configured; then the client is `address`); else the 401 message.
  Result<std::string> Authenticate(const std::string& presented, const std::string& address) const;

  // 0 if the client may go on, else the seconds it should wait (429).
  int Admit(const std::string& client);

 private:
  struct Bucket {
    double tokens = 0;
    std::chrono::steady_clock::time_point last;
  };
  struct Buckets {  // behind a pointer, so AccessControl can move
    std::mutex mutex;
    std::map<std::string, Bucket> by_client;
    std::chrono::steady_clock::time_point last_sweep{};
  };
  AccessOptions options_;
  std::vector<std::string> keys_;
  std::unique_ptr<Buckets> buckets_ = std::make_unique<Buckets>();
};

}  // namespace mocapnet::server
