// RedisSessionStore: the durable record of streaming sessions in Redis
// (--session-store redis://HOST:PORT[/DB]), shared by every replica, so any
// replica can continue any session (server/README.md, "Shared session
// store").
//
// A session's record, under the prefix mocapnet:session:<id>:
//   :meta    hash  settings (the open request's fields as the server read
//                  them, JSON), owner, next_frame (the frames committed)
//   :inputs  list  one element per frame: its people as the server read
//                  them (EncodeFrameInput, binary)
//   :rows    list  one element per frame: the frame's reply entry (JSON),
//                  what the client was told
//   :lapse   string the owner; it outlives the others by an hour, so that a
//                  session that expired (or that Redis evicted) is told
//                  apart from one never opened or closed (Lapsed)
// and two sorted sets of session ids scored by their expiry time (Unix
// seconds), for the limits: mocapnet:sessions (all) and
// mocapnet:client:<hash of the owner> (one client's). Every key of a session
// has the idle TTL (:lapse an hour more), refreshed by every use (Touch,
// Commit); Delete removes them all.
//
// Estimation is deterministic, so the settings and the inputs determine
// everything else (tracker, hysteresis, filters, offline smoothing, floor):
// a replica rebuilds a session by replaying its inputs (Service), and the
// rows let it check that it computes what was acknowledged.
//
// Atomicity: Create and Commit are Lua scripts (EVAL), each one atomic in
// Redis: Commit checks next_frame == first_frame, appends the inputs and
// rows, advances next_frame and refreshes the TTLs, or changes nothing.
// Lua rather than WATCH/MULTI/EXEC: one round trip, and no retry loop of
// transactions aborted by concurrent touches.
//
// Errors: kIoError when Redis cannot be reached or answers with an error
// (the caller answers 503 session_store_unavailable); kCorrupt for a record
// that is not what this server writes. Connections are pooled and reopened
// after a failure, so the store recovers by itself when Redis returns.
// Each operation observes its latency and counts its failures in Metrics
// (mocapnet_session_store_seconds{op}, mocapnet_session_store_errors_total{op}).
//
// Thread safety: every method may be called from any thread.
#pragma once

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "metrics.h"
#include "mocapnet/status.h"
#include "mocapnet/thread_annotations.h"
#include "request.h"

struct redisContext;
struct redisReply;

namespace mocapnet::server {

struct RedisAddress {
  std::string host;
  int port = 6379;
  int db = 0;
};

// "redis://HOST:PORT" or "redis://HOST:PORT/DB"; errors name `option`.
Result<RedisAddress> ParseRedisUrl(const std::string& url, const std::string& option = "--session-store");

// One frame's people (points and detector ids), bit for bit, in a compact
// binary form (host byte order: the replicas run the same build).
std::string EncodeFrameInput(const DetectionFrames& frames, int frame);
// Appends the decoded frame to `out`; kCorrupt naming `what` if malformed.
Status DecodeFrameInput(const std::string& bytes, const std::string& what, DetectionFrames* out);

struct StoreLimits {
  std::chrono::seconds ttl{300};  // idle expiry (SessionLimits::idle_timeout)
  int max_sessions = 64;          // in the store, all replicas together
  int max_per_client = 16;        // one owner's, all replicas together
};

class RedisSessionStore {
 public:
  struct Record {
    std::string settings;  // JSON
    std::string owner;
    int next_frame = 0;
  };
  // Commit's answer: committed, or not (next_frame was not first_frame, or
  // the session is gone: next_frame -1). next_frame: the frames committed now.
  struct CommitOutcome {
    bool committed = false;
    int next_frame = -1;
  };

  RedisSessionStore(RedisAddress address, StoreLimits limits, Metrics* metrics);
  ~RedisSessionStore();
  RedisSessionStore(const RedisSessionStore&) = delete;
  RedisSessionStore& operator=(const RedisSessionStore&) = delete;

  // A new record with next_frame 0. kInvalidArgument if the id is taken,
  // kUnavailable when the store holds max_sessions, kResourceExhausted when
  // `owner` has max_per_client.
  Status Create(const std::string& id, const std::string& settings, const std::string& owner);
  // The record, or nullopt if there is none (never opened, closed, expired,
  // or lost by Redis). Does not refresh the TTL.
  Result<std::optional<Record>> Load(const std::string& id);
  // Whether `id`'s record lapsed within the last hour (idle expiry or
  // eviction) rather than being closed or never opened, with `owner` as its
  // owner (any owner if empty). Meaningful after Load found no record.
  Result<bool> Lapsed(const std::string& id, const std::string& owner);
  // Refreshes the TTLs; the committed frames, or -1 if the session is gone.
  Result<int> Touch(const std::string& id, const std::string& owner);
  // Frames [from, to) of the record: their inputs and rows.
  Status Frames(const std::string& id, int from, int to, std::vector<std::string>* inputs,
                std::vector<std::string>* rows);
  // Commits frames first_frame.. (inputs[i], rows[i]) atomically (above).
  Result<CommitOutcome> Commit(const std::string& id, const std::string& owner, int first_frame,
                               const std::vector<std::string>& inputs, const std::vector<std::string>& rows);
  // Removes the record; false if there was none.
  Result<bool> Delete(const std::string& id, const std::string& owner);
  // Whether Redis answers now (for /readyz).
  bool Ping();

  const RedisAddress& address() const { return address_; }

 private:
  struct Connection;
  // Runs one command (argv) on a pooled connection, observing latency under
  // `op`. `idempotent` commands are retried once on a new connection when a
  // pooled one turns out to be dead (Redis restarted).
  Result<std::shared_ptr<redisReply>> Run(const char* op, const std::vector<std::string>& argv, bool idempotent);
  Result<std::shared_ptr<redisReply>> RunOnce(const std::vector<std::string>& argv, bool* reused);
  std::unique_ptr<Connection> Acquire(bool* reused);
  void Release(std::unique_ptr<Connection> connection);
  void DropIdle();  // after a failure: the other pooled connections are likely dead too

  const RedisAddress address_;
  const StoreLimits limits_;
  Metrics* const metrics_;
  Mutex mutex_;
  std::vector<std::unique_ptr<Connection>> idle_ GUARDED_BY(mutex_);
};

}  // namespace mocapnet::server
