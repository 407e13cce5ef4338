#include "events.h"

#include <algorithm>

namespace mocapnet::server {

EventSubscriber::Batch EventSubscriber::Next(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  ready_.wait_for(lock, timeout, [&] { return !queue_.empty() || ended_ || skipped_ > 0; });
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
    std::lock_guard<std::mutex> lock(mutex_);
    if (queue_.size() >= capacity_) {
      queue_.pop_front();
      ++skipped_;
    }
    queue_.push_back(event);
  }
  ready_.notify_all();
}

void EventSubscriber::End() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ended_ = true;
  }
  ready_.notify_all();
}

std::shared_ptr<EventSubscriber> SessionEvents::Subscribe() {
  auto subscriber = std::make_shared<EventSubscriber>(capacity_);
  std::lock_guard<std::mutex> lock(mutex_);
  if (ended_) {
    subscriber->End();
  } else {
    subscribers_.push_back(subscriber);
  }
  return subscriber;
}

void SessionEvents::Unsubscribe(const EventSubscriber* subscriber) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::erase_if(subscribers_, [&](const auto& s) { return s.get() == subscriber; });
}

void SessionEvents::Publish(const std::vector<SessionEvent>& events) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& subscriber : subscribers_) {
    for (const SessionEvent& event : events) subscriber->Push(event);
  }
}

void SessionEvents::End() {
  std::lock_guard<std::mutex> lock(mutex_);
  ended_ = true;
  for (const auto& subscriber : subscribers_) subscriber->End();
  subscribers_.clear();
}

int SessionEvents::subscribers() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(subscribers_.size());
}

}  // namespace mocapnet::server
