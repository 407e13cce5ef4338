// SessionEvents: a session's estimated frames, fanned out to its live
// subscribers (GET /v1/sessions/{id}/events, Server-Sent Events).
//
// Every append publishes one event per frame, in order, under the session's
// mutex (so subscribers see frames in the order they were estimated). A
// subscriber has its own queue of at most `capacity` events: when an event
// arrives at a full queue, the oldest queued event is dropped and counted
// as skipped. So Publish never waits for a subscriber, and a slow one (a
// browser in a background tab, a congested link) loses frames instead of
// slowing appends or other subscribers; a subscriber that stops reading
// altogether is dropped by its writer (the HTTP front's bounded write).
// The events' text is shared between subscribers, never copied per queue.
// A subscriber holds at most 2 x capacity events: its queue and the batch
// its writer took from it (Next takes the whole queue).
//
// Thread safety: every method may be called from any thread. Publish holds
// the hub's mutex and each queue's mutex only to push shared pointers.
#pragma once

#include <chrono>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "mocapnet/thread_annotations.h"

namespace mocapnet::server {

// Events one subscriber may have queued: 4 s of a 30 fps stream, so a
// browser that stalls for a moment (a tab switch, a garbage collection)
// loses nothing, and a queue holds at most 120 rows (~150 KB; a "people":
// "all" frame of 16 people ~2.4 MB).
inline constexpr size_t kEventQueueFrames = 120;

// One frame's event: the frame number in the session and its JSON text.
struct SessionEvent {
  int frame = 0;
  std::shared_ptr<const std::string> data;
};

class EventSubscriber {
 public:
  explicit EventSubscriber(size_t capacity) : capacity_(capacity) {}

  struct Batch {
    std::vector<SessionEvent> events;  // in frame order
    int skipped = 0;                   // events dropped from this queue since the last batch
    bool ended = false;                // the session ended; no events follow these
  };
  // Waits up to `timeout` for events or the session's end; returns (and
  // removes) whatever is queued. Writers wait in short slices, so that they
  // notice a stopping server and a client that went away.
  Batch Next(std::chrono::milliseconds timeout);

 private:
  friend class SessionEvents;
  void Push(const SessionEvent& event);
  void End();

  const size_t capacity_;
  Mutex mutex_;
  CondVar ready_;
  std::deque<SessionEvent> queue_ GUARDED_BY(mutex_);
  int skipped_ GUARDED_BY(mutex_) = 0;
  bool ended_ GUARDED_BY(mutex_) = false;
};

class SessionEvents {
 public:
  // Each subscriber queues at most `capacity` events (at least 1).
  explicit SessionEvents(size_t capacity) : capacity_(capacity < 1 ? 1 : capacity) {}

  // A new subscriber, receiving the events published from now on. After
  // End(), the subscriber is ended at once.
  std::shared_ptr<EventSubscriber> Subscribe();
  void Unsubscribe(const EventSubscriber* subscriber);
  // Queues the events for every subscriber (dropping each full queue's oldest).
  void Publish(const std::vector<SessionEvent>& events);
  // The session closed or expired: every subscriber ends after its queue.
  void End();
  int subscribers() const;

 private:
  const size_t capacity_;
  mutable Mutex mutex_;
  std::vector<std::shared_ptr<EventSubscriber>> subscribers_ GUARDED_BY(mutex_);
  bool ended_ GUARDED_BY(mutex_) = false;
};

}  // namespace mocapnet::server
