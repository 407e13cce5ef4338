#include "mocapnet/client/pipeline.h"

namespace mocapnet::client {

Result<std::unique_ptr<Pipeline>> Pipeline::Open(const Endpoint& endpoint, const ClientOptions& options, int depth) {
  if (depth < 1) return Status::InvalidArgument("pipeline depth must be at least 1");
  std::unique_ptr<Pipeline> p(new Pipeline());
  for (int i = 0; i < depth; ++i) {
    Result<std::unique_ptr<Connection>> c = Connection::Open(endpoint, options);
    if (!c.ok()) return c.status();
    p->connections_.push_back(std::move(*c));
  }
  for (auto& c : p->connections_) p->threads_.emplace_back([raw = p.get(), c = c.get()] { raw->Work(c); });
  return p;
}

Pipeline::~Pipeline() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    jobs_.clear();
  }
  job_ready_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void Pipeline::Submit(std::uint64_t tag, Request request) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    jobs_.push_back(Job{tag, std::move(request), std::chrono::steady_clock::now()});
    ++pending_;
  }
  job_ready_.notify_one();
}

int Pipeline::CancelQueued() {
  std::lock_guard<std::mutex> lock(mutex_);
  const int dropped = static_cast<int>(jobs_.size());
  jobs_.clear();
  pending_ -= dropped;
  return dropped;
}

std::optional<Completion> Pipeline::Next(std::chrono::milliseconds wait) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!done_ready_.wait_for(lock, wait, [&] { return !done_.empty(); })) return std::nullopt;
  Completion c = std::move(done_.front());
  done_.pop_front();
  --pending_;
  return c;
}

void Pipeline::Work(Connection* connection) {
  while (true) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      job_ready_.wait(lock, [&] { return stopping_ || !jobs_.empty(); });
      if (stopping_) return;
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    Completion c{job.tag, connection->Call(job.request), 0};
    c.latency_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - job.submitted).count();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_.push_back(std::move(c));
    }
    done_ready_.notify_one();
  }
}

}  // namespace mocapnet::client
