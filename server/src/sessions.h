// Streaming sessions: a client appends frames in order and may fetch the
// complete BVH of everything so far at any time.
//
// A session keeps its settings (model, frame size, fps, threshold, temporal
// filtering, refinement, people) and a TrackedMotion (tracked_motion.h): the
// tracker's state and the motion of the main performer ("people": "main",
// one row per frame appended) or of every tracked person ("all"). Appends are applied
// one at a time, in order (Session::mutex is held for the whole append,
// estimation included), so no frame is dropped or reordered. A client that
// pipelines appends numbers them (first_frame): an append that arrives
// before an earlier one waits for it up to a bounded time (WaitForTurn).
//
// Limits: at most max_sessions open at once (Open fails with kUnavailable),
// at most max_frames per session (the append is refused whole; in a
// "people": "all" session max_frames bounds the person-frames,
// TrackedMotion::person_frames), and a
// session idle for longer than idle_timeout is closed by ExpireIdle(). The
// ids of the last kRememberedExpired expired sessions are remembered, so a
// client is told "expired" rather than "unknown".
//
// Events: each session fans its estimated frames out to live subscribers
// (Session::events, events.h); closing or expiring a session ends them.
//
// Owners: a session belongs to the client that opened it. Find and Expired
// given an owner treat another owner's session as unknown, so that a client
// cannot use, or even confirm, an id it did not open. Ids are secrets (128
// random bits): logs name a session by SessionLogName instead.
//
// As a cache (SessionStore::Role::kCache, with the shared store of
// redis_store.h): the store's record is the session and this holds the
// live state of the sessions this replica served lately. Then Open evicts
// the least recently used idle session when full instead of refusing, owners
// are not counted (the shared store counts them), and ExpireIdle and Drop
// forget a session without remembering it as expired: it lives on in the
// store. A Session marked `closed` is then only gone from this cache (a
// request that finds it so looks it up again).
//
// Thread safety: SessionStore methods may be called from any thread; a
// Session's mutable state is guarded by its own mutex.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "mocapnet/camera.h"
#include "mocapnet/keypoints.h"
#include "mocapnet/refine.h"
#include "mocapnet/server/server.h"
#include "events.h"
#include "request.h"
#include "mocapnet/status.h"
#include "mocapnet/thread_annotations.h"
#include "tracked_motion.h"

namespace mocapnet::server {

using Clock = std::chrono::steady_clock;

struct SessionSettings {
  double lambda = 1.0;
  int width = 0, height = 0;
  double fps = 30;
  float threshold = keypoints::kDefaultConfidenceThreshold;
  Camera camera;  // the lens of the session's video (request.h, CameraField)
  TemporalOptions temporal;
  RefineOptions refine;
  std::shared_ptr<const Refiner> refiner;  // null when refine.enabled is false; through `proportions`
  ProportionsRequest proportions;          // as asked (request.h); "auto" refines the complete BVH through the estimate
  PeopleMode people = PeopleMode::kMain;
  bool floor = false;  // the motion upright on its floor (mocapnet/floor.h, SequenceMotion::SetFloor)
};

class Session {
 public:
  Session(std::string id, SessionSettings settings, TrackedMotion motion, std::string owner = "")
      : id(std::move(id)), owner(std::move(owner)), settings(settings),
        motion(std::move(motion)) {}

  const std::string id;
  const std::string owner;  // the client that opened it (AccessControl's name)
  const SessionSettings settings;
  uint64_t opened = 0;  // the store's count of sessions opened when this one was (set by Open)

  // Waits (`mutex` held) until the session's next frame is `first_frame`,
  // up to `timeout`. Returns false on timeout or when the session was
  // closed meanwhile.
  bool WaitForTurn(int first_frame, std::chrono::milliseconds timeout) REQUIRES(mutex);
  // Wakes appends waiting for their turn (call after an append, lock held or not).
  void NotifyAppended() { turn_.SignalAll(); }

  Mutex mutex;
  SessionEvents events{kEventQueueFrames};  // its own lock; published to with `mutex` held
  TrackedMotion motion GUARDED_BY(mutex);
  Clock::time_point last_used GUARDED_BY(mutex) = Clock::now();
  bool closed GUARDED_BY(mutex) = false;

 private:
  CondVar turn_;
};

// How logs name a session: "s-" and 8 hex digits of a hash of its id.
std::string SessionLogName(const std::string& id);
// Whether `id` is 32 lowercase hex digits, the form of every session id.
bool IsSessionId(const std::string& id);

class SessionStore {
 public:
  static constexpr size_t kRememberedExpired = 4096;
  enum class Role { kStore, kCache };

  explicit SessionStore(SessionLimits limits, Role role = Role::kStore);

  // A new session with a random 128-bit id, or with `id` when given (32
  // lowercase hex digits, not in use: a load balancer that routes by id
  // chooses it, so the session lands on the replica its id hashes to).
  // kUnavailable when full; kInvalidArgument for a malformed or taken id;
  // kResourceExhausted when `owner` has max_per_client sessions open.
  Result<std::shared_ptr<Session>> Open(const SessionSettings& settings, TrackedMotion motion,
                                        const std::string& id = "", const std::string& owner = "");
  // kNotFound for an unknown id, or one `owner` (when not "") did not open;
  // the message says when it expired instead.
  Result<std::shared_ptr<Session>> Find(const std::string& id, const std::string& owner = "");
  // Whether `id` is one of the remembered expired sessions (of `owner`, when not "").
  bool Expired(const std::string& id, const std::string& owner = "") const;
  // The open sessions of `owner`, oldest first.
  std::vector<std::shared_ptr<Session>> List(const std::string& owner) const;
  // Removes the session; false if it was not open.
  bool Close(const std::string& id);
  // Closes sessions idle since before now - idle_timeout; returns how many.
  int ExpireIdle(Clock::time_point now);
  // Removes `session` (if it is still the one under its id) without taking
  // its mutex: the caller holds it and marks it closed.
  void Drop(const Session& session);
  // A random 128-bit id (32 lowercase hex digits).
  std::string NewId();

  int open() const;
  const SessionLimits& limits() const { return limits_; }

 private:
  std::string NewIdLocked() REQUIRES(mutex_);
  void Forget(const Session& session) REQUIRES(mutex_);  // the owner's count
  bool EvictLeastRecent() REQUIRES(mutex_);              // (kCache) an idle session, if any

  const SessionLimits limits_;
  const Role role_;
  mutable Mutex mutex_;
  std::map<std::string, std::shared_ptr<Session>> sessions_ GUARDED_BY(mutex_);
  std::map<std::string, int> open_by_owner_ GUARDED_BY(mutex_);
  std::deque<std::string> expired_order_ GUARDED_BY(mutex_);
  std::map<std::string, std::string> expired_ GUARDED_BY(mutex_);  // id -> owner
  std::mt19937_64 random_ GUARDED_BY(mutex_);
  uint64_t opened_ GUARDED_BY(mutex_) = 0;  // sessions opened so far
};

}  // namespace mocapnet::server
