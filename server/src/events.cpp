#include "events.h"

#include <algorithm>

namespace mocapnet::server {

EventSubscriber::Batch EventSubscriber::Next(std::chrono::milliseconds timeout) {
  MutexLock lock(&mutex_);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (queue_.empty() && !ended_ && skipped_ == 0) {
    if (!ready_.WaitUntil(&mutex_, deadline)) break;
  }
  Batch batch;
  batch.events.assign(queue_.begin(), queue_.end());
  queue_.clear();
  batch.skipped = skipped_;
  skipped_ = 0;
  batch.ended = ended_;
  return batch;
}

void EventSubscriber::Push(const SessionEvent& event) {
  {
    MutexLock lock(&mutex_);
    if (queue_.size() >= capacity_) {
      queue_.pop_front();
      ++skipped_;
    }
    queue_.push_back(event);
  }
  ready_.SignalAll();
}

void EventSubscriber::End() {
  {
    MutexLock lock(&mutex_);
    ended_ = true;
  }
  ready_.SignalAll();
}

std::shared_ptr<EventSubscriber> SessionEvents::Subscribe() {
  auto subscriber = std::make_shared<EventSubscriber>(capacity_);
  MutexLock lock(&mutex_);
  if (ended_) {
    subscriber->End();
  } else {
    subscribers_.push_back(subscriber);
  }
  return subscriber;
}

void SessionEvents::Unsubscribe(const EventSubscriber* subscriber) {
  MutexLock lock(&mutex_);
  std::erase_if(subscribers_, [&](const auto& s) { return s.get() == subscriber; });
}

void SessionEvents::Publish(const std::vector<SessionEvent>& events) {
  MutexLock lock(&mutex_);
  for (const auto& subscriber : subscribers_) {
    for (const SessionEvent& event : events) subscriber->Push(event);
  }
}

void SessionEvents::End() {
  MutexLock lock(&mutex_);
  ended_ = true;
  for (const auto& subscriber : subscribers_) subscriber->End();
  subscribers_.clear();
}

int SessionEvents::subscribers() const {
  MutexLock lock(&mutex_);
  return static_cast<int>(subscribers_.size());
}

}  // namespace mocapnet::server
