#include "sessions.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>

namespace mocapnet::server {

bool Session::WaitForTurn(int first_frame, std::chrono::milliseconds timeout) {
  const Clock::time_point deadline = Clock::now() + timeout;
  while (!closed && motion.frames() < first_frame) {
    if (!turn_.WaitUntil(&mutex, deadline)) break;
  }
  return !closed && motion.frames() >= first_frame;
}

SessionStore::SessionStore(SessionLimits limits, Role role)
    : limits_(limits), role_(role), random_(std::random_device{}()) {}

std::string SessionStore::NewId() {
  MutexLock lock(&mutex_);
  return NewIdLocked();
}

std::string SessionStore::NewIdLocked() {
  char text[33];
  std::snprintf(text, sizeof text, "%016llx%016llx", static_cast<unsigned long long>(random_()),
                static_cast<unsigned long long>(random_()));
  return text;
}

bool IsSessionId(const std::string& id) {
  return id.size() == 32 && id.find_first_not_of("0123456789abcdef") == std::string::npos;
}

Result<std::shared_ptr<Session>> SessionStore::Open(const SessionSettings& settings, TrackedMotion motion,
                                                    const std::string& proposed, const std::string& owner) {
  if (!proposed.empty() && !IsSessionId(proposed)) {
    return Status::InvalidArgument("session id '" + proposed.substr(0, 64) + "' is not 32 lowercase hex digits");
  }
  MutexLock lock(&mutex_);
  if (static_cast<int>(sessions_.size()) >= limits_.max_sessions && !(role_ == Role::kCache && EvictLeastRecent())) {
    return Status::Unavailable("too many open sessions (the limit is " + std::to_string(limits_.max_sessions) +
                               "); close one or retry later");
  }
  if (const auto n = open_by_owner_.find(owner);
      role_ == Role::kStore && n != open_by_owner_.end() && n->second >= limits_.max_per_client) {
    return Status::ResourceExhausted("client " + owner + " has " + std::to_string(n->second) +
                                     " sessions open, its limit; close one first");
  }
  if (!proposed.empty() && (sessions_.count(proposed) || expired_.count(proposed))) {
    return Status::InvalidArgument("session id " + proposed + " is already in use");
  }
  std::string id = proposed.empty() ? NewIdLocked() : proposed;
  while (sessions_.count(id) || expired_.count(id)) id = NewIdLocked();
  auto session = std::make_shared<Session>(id, settings, std::move(motion), owner);  // last used now
  session->opened = ++opened_;
  sessions_[id] = session;
  ++open_by_owner_[owner];
  return session;
}

std::string SessionLogName(const std::string& id) {
  uint64_t hash = 1469598103934665603ull;  // FNV-1a
  for (unsigned char c : id) hash = (hash ^ c) * 1099511628211ull;
  char text[16];
  std::snprintf(text, sizeof text, "s-%08x", static_cast<unsigned>(hash >> 32));
  return text;
}

Result<std::shared_ptr<Session>> SessionStore::Find(const std::string& id, const std::string& owner) {
  MutexLock lock(&mutex_);
  const auto it = sessions_.find(id);
  if (it != sessions_.end() && (owner.empty() || it->second->owner == owner)) return it->second;
  if (const auto e = expired_.find(id); e != expired_.end() && (owner.empty() || e->second == owner)) {
    return Status::NotFound("session " + id + " expired after " + std::to_string(limits_.idle_timeout.count()) +
                            " s without requests");
  }
  return Status::NotFound("no session " + id.substr(0, 64));
}

bool SessionStore::EvictLeastRecent() {
  std::shared_ptr<Session> oldest;
  Clock::time_point oldest_used;  // read under oldest's lock: requests write it under theirs
  for (const auto& [id, session] : sessions_) {
    if (!session->mutex.TryLock()) continue;  // a busy session is not evicted
    if (!oldest || session->last_used < oldest_used) {
      oldest = session;
      oldest_used = session->last_used;
    }
    session->mutex.Unlock();
  }
  if (!oldest) return false;
  sessions_.erase(oldest->id);
  Forget(*oldest);
  // Marked closed under its own mutex. If a request took it since the scan,
  // that request finishes on the detached state (the shared store's record,
  // not this cache, is the session) and the next one looks the session up again.
  if (oldest->mutex.TryLock()) {
    oldest->closed = true;
    oldest->NotifyAppended();
    oldest->mutex.Unlock();
  }
  return true;
}

void SessionStore::Drop(const Session& session) {
  MutexLock lock(&mutex_);
  const auto it = sessions_.find(session.id);
  if (it == sessions_.end() || it->second.get() != &session) return;
  Forget(session);
  sessions_.erase(it);
}

void SessionStore::Forget(const Session& session) {
  const auto n = open_by_owner_.find(session.owner);
  if (n != open_by_owner_.end() && --n->second <= 0) open_by_owner_.erase(n);
}

bool SessionStore::Expired(const std::string& id, const std::string& owner) const {
  MutexLock lock(&mutex_);
  const auto e = expired_.find(id);
  return e != expired_.end() && (owner.empty() || e->second == owner);
}

bool SessionStore::Close(const std::string& id) {
  std::shared_ptr<Session> session;
  {
    MutexLock lock(&mutex_);
    const auto it = sessions_.find(id);
    if (it == sessions_.end()) return false;
    session = it->second;
    sessions_.erase(it);
    Forget(*session);
  }
  MutexLock lock(&session->mutex);
  session->closed = true;
  session->NotifyAppended();
  session->events.End();
  return true;
}

int SessionStore::ExpireIdle(Clock::time_point now) {
  std::vector<std::shared_ptr<Session>> idle;
  {
    MutexLock lock(&mutex_);
    for (const auto& [id, session] : sessions_) {
      // A session busy with a request is not idle; TryLock skips it.
      if (!session->mutex.TryLock()) continue;
      if (now - session->last_used > limits_.idle_timeout) idle.push_back(session);
      session->mutex.Unlock();
    }
    for (const auto& session : idle) {
      sessions_.erase(session->id);
      Forget(*session);
      if (role_ == Role::kCache) continue;  // it lives on in the shared store
      expired_[session->id] = session->owner;
      expired_order_.push_back(session->id);
      if (expired_order_.size() > kRememberedExpired) {
        expired_.erase(expired_order_.front());
        expired_order_.pop_front();
      }
    }
  }
  for (const auto& session : idle) {
    MutexLock lock(&session->mutex);
    session->closed = true;
    session->NotifyAppended();
    session->events.End();
  }
  return static_cast<int>(idle.size());
}

std::vector<std::shared_ptr<Session>> SessionStore::List(const std::string& owner) const {
  std::vector<std::shared_ptr<Session>> out;
  {
    MutexLock lock(&mutex_);
    for (const auto& [id, session] : sessions_) {
      if (session->owner == owner) out.push_back(session);
    }
  }
  // Oldest first: a session's age is its order of opening for its owner.
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a->opened < b->opened; });
  return out;
}

int SessionStore::open() const {
  MutexLock lock(&mutex_);
  return static_cast<int>(sessions_.size());
}

}  // namespace mocapnet::server
