#include "mocapnet/client/remote.h"

#include <algorithm>
#include <cstdlib>
#include <thread>

#include "mocapnet/client/pipeline.h"

namespace mocapnet::client {

namespace {

using Clock = std::chrono::steady_clock;
constexpr std::chrono::milliseconds kPoll{50};

// A connection for the session's own operations and its open session.
struct OpenedSession {
  std::unique_ptr<Connection> connection;
  std::string id;
};

Result<OpenedSession> Open(const Endpoint& endpoint, const ClientOptions& client, const SessionSettings& settings) {
  Result<std::unique_ptr<Connection>> c = Connection::Open(endpoint, client);
  if (!c.ok()) return c.status();
  Result<std::string> id = OpenSession(**c, settings);
  if (!id.ok()) return id.status();
  return OpenedSession{std::move(*c), *id};
}

// The rows of a finished append, or why there are none. A retried append
// the server already had is answered, its rows unknown: held poses.
Result<std::vector<AnsweredFrame>> Answer(const Completion& c, int count) {
  const int first = static_cast<int>(c.tag);
  const std::string what = "appending frames " + std::to_string(first) + ".." + std::to_string(first + count - 1);
  if (c.exchange.retried_duplicate) return std::vector<AnsweredFrame>(count, AnsweredFrame{RowKind::kTooFewPoints, {}});
  if (Status s = c.exchange.ToStatus(what); !s.ok()) return s;
  return ParseAppendReply(c.exchange.reply, first, count);
}

// The frame count of a BVH text ("Frames: N"), T-pose excluded.
int BvhFrames(const std::string& bvh) {
  const size_t at = bvh.find("\nFrames:");
  return at == std::string::npos ? 0 : std::max(0, std::atoi(bvh.c_str() + at + 8) - 1);
}

}  // namespace

Result<std::string> ConvertRemotely(const Endpoint& endpoint, const ClientOptions& client,
                                    std::span<const SentFrame> frames, const ConvertOptions& options) {
  if (frames.empty()) return Status::InvalidArgument("no frames to convert");
  if (options.frames_per_request < 1) return Status::InvalidArgument("frames per request must be at least 1");
  Result<OpenedSession> session = Open(endpoint, client, options.session);
  if (!session.ok()) return session.status();
  Result<std::unique_ptr<Pipeline>> pipeline = Pipeline::Open(endpoint, client, options.depth);
  if (!pipeline.ok()) return pipeline.status();
  const int total = static_cast<int>(frames.size()), per = options.frames_per_request;
  int next = 0, answered = 0;
  Status failure;
  while (failure.ok() && answered < total) {
    while (next < total && (*pipeline)->pending() < 2 * options.depth) {
      const int n = std::min(per, total - next);
      (*pipeline)->Submit(next, AppendRequest(session->id, next, frames.subspan(next, n)));
      next += n;
    }
    std::optional<Completion> c = (*pipeline)->Next(kPoll);
    if (!c) continue;
    const int n = std::min(per, total - static_cast<int>(c->tag));
    Result<std::vector<AnsweredFrame>> rows = Answer(*c, n);
    if (!rows.ok()) {
      failure = rows.status();
      (*pipeline)->CancelQueued();
    }
    answered += n;
    if (options.progress && failure.ok()) options.progress(answered, total);
  }
  pipeline->reset();  // the appends in flight finish first
  Result<std::string> bvh = failure.ok() ? FetchSessionBvh(*session->connection, session->id) : Result<std::string>(failure);
  CloseSession(*session->connection, session->id).IgnoreError();  // best effort: else it expires on the server
  return bvh;
}

namespace {

// The stream's state while it plays.
class Player {
 public:
  Player(std::span<const SentFrame> frames, const StreamOptions& options, Pipeline* pipeline, const std::string& session)
      : frames_(frames), options_(options), pipeline_(pipeline), session_(session), answers_(frames.size()) {}

  void Play(StreamOutcome* out) {
    start_ = Clock::now();
    const auto period = std::chrono::duration<double>(1.0 / options_.session.fps);
    for (int i = 0; i < static_cast<int>(frames_.size()) && failure_.ok(); ++i) {
      const auto due = start_ + std::chrono::duration_cast<Clock::duration>(period * i);
      if (!WaitUntil(due)) {
        out->stopped = true;
        break;
      }
      pipeline_->Submit(i, AppendRequest(session_, i, frames_.subspan(i, 1)));
      ++sent_;
    }
    while (pipeline_->pending() > 0) Collect(kPoll);
    out->sent = sent_;
    out->answered = answered_;
    out->failure = failure_;
    out->latencies_ms = latencies_;
    out->seconds = std::chrono::duration<double>(Clock::now() - start_).count();
  }

  // The answered frames from the first on, up to the first unanswered one.
  std::vector<AnsweredFrame> AnsweredPrefix() const {
    std::vector<AnsweredFrame> out;
    for (const auto& a : answers_) {
      if (!a) break;
      out.push_back(*a);
    }
    return out;
  }

 private:
  // Collects replies until `due`; false if the stream was told to stop.
  bool WaitUntil(Clock::time_point due) {
    while (true) {
      if (options_.stop && options_.stop()) return false;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(due - Clock::now());
      if (left.count() <= 0) return true;
      Collect(std::min(left, kPoll));
    }
  }

  void Collect(std::chrono::milliseconds wait) {
    std::optional<Completion> c = pipeline_->Next(wait);
    if (!c) return;
    Result<std::vector<AnsweredFrame>> rows = Answer(*c, 1);
    if (!rows.ok()) {
      if (failure_.ok()) failure_ = rows.status();
      sent_ -= pipeline_->CancelQueued();  // frames queued behind the failure are not sent
      return;
    }
    answers_[c->tag] = (*rows)[0];
    ++answered_;
    latencies_.push_back(c->latency_ms);
    if (options_.progress) {
      options_.progress({sent_, answered_, static_cast<int>(frames_.size()),
                         std::chrono::duration<double>(Clock::now() - start_).count(), c->latency_ms});
    }
  }

  std::span<const SentFrame> frames_;
  const StreamOptions& options_;
  Pipeline* pipeline_;
  const std::string& session_;
  std::vector<std::optional<AnsweredFrame>> answers_;
  std::vector<double> latencies_;
  Clock::time_point start_;
  int sent_ = 0, answered_ = 0;
  Status failure_;
};

}  // namespace

Result<StreamOutcome> StreamRemotely(const Endpoint& endpoint, const ClientOptions& client,
                                     std::span<const SentFrame> frames, const StreamOptions& options) {
  if (frames.empty()) return Status::InvalidArgument("no frames to stream");
  Result<OpenedSession> session = Open(endpoint, client, options.session);
  if (!session.ok()) return session.status();
  Result<std::unique_ptr<Pipeline>> pipeline = Pipeline::Open(endpoint, client, options.depth);
  if (!pipeline.ok()) return pipeline.status();
  StreamOutcome out;
  Player player(frames, options, pipeline->get(), session->id);
  player.Play(&out);
  pipeline->reset();

  Result<std::string> bvh = FetchSessionBvh(*session->connection, session->id);
  if (bvh.ok()) {
    out.bvh = std::move(*bvh);
    out.kept = BvhFrames(out.bvh);
    CloseSession(*session->connection, session->id).IgnoreError();  // best effort: else it expires on the server
    return out;
  }
  if (out.failure.ok()) out.failure = bvh.status();
  const std::vector<AnsweredFrame> answered = player.AnsweredPrefix();
  out.assembled_locally = true;
  out.kept = static_cast<int>(answered.size());
  if (!answered.empty()) out.bvh = FormatBvh(AssembleAnswered(answered, options.session.fps));
  return out;
}

}  // namespace mocapnet::client
