#include "zmq_front.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <sys/eventfd.h>
#include <unistd.h>
#include <zmq_addon.hpp>

#include "mocapnet/keypoint_json.h"
#include "mocapnet/proto/operations.h"
#include "thread_name.h"

namespace mocapnet::server {

namespace {

constexpr size_t kMaxIdBytes = 256;

std::string Dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

// The ZeroMQ reply message of a Service reply: its body, "id", "status",
// "retry_after_s", and a file reply's contents as a field.
std::string ReplyMessage(const json& id, Reply reply) {
  if (!reply.text.empty()) {  // {"id": ..., "status": ..., and the text's members}
    std::string message = "{\"id\":" + Dump(id) + ",\"status\":" + std::to_string(reply.status);
    if (reply.text != "{}") message += ',';
    message.append(reply.text, 1);
    return message;
  }
  if (reply.retry_after_s > 0) reply.body["retry_after_s"] = reply.retry_after_s;
  if (!reply.content_type.empty()) {
    reply.body[reply.content_type == std::string(kBvhContentType) ? "bvh" : "text"] = std::move(reply.file);
  }
  reply.body["id"] = id;
  reply.body["status"] = reply.status;
  return Dump(reply.body);
}

// The envelope of a received message: [identity] from a DEALER,
// [identity, ""] from a REQ (its empty delimiter part).
std::vector<zmq::message_t> Envelope(std::vector<zmq::message_t>& parts) {
  std::vector<zmq::message_t> envelope;
  envelope.push_back(std::move(parts[0]));
  if (parts.size() >= 2 && parts[1].size() == 0) envelope.emplace_back();
  return envelope;
}

// Ops answered on the I/O thread: cheap, and never waiting.
bool AnsweredAtOnce(const std::string& op) { return op == "health" || op == "ready"; }

// Frames of an estimate request, for the window (at least 1).
int FramesOf(const json& request) {
  const auto frames = request.find("frames");
  return frames != request.end() && frames->is_array() ? std::max<int>(1, static_cast<int>(frames->size())) : 1;
}

// Dispatches one parsed request to the Service.
Reply Dispatch(Service* service, const std::string& op, const json& request, const std::string& client) {
  auto session_id = [&]() -> std::string {
    const auto s = request.find("session");
    return s != request.end() && s->is_string() ? s->get<std::string>() : "";
  };
  if (op == "health") return service->Health();
  if (op == "ready") return service->Ready();
  if (op == "metrics") return service->MetricsText();
  if (op == "models") return service->Models();
  if (op == "skeleton") return service->Skeleton();
  if (op == "estimate") return service->Estimate(request);
  if (op == "convert") return service->Convert(request);
  if (op == "session.open") return service->OpenSession(request, client);
  const proto::Operation* row = proto::FindZmqOperation(op);
  if (row && row->needs_session) {
    const std::string id = session_id();
    if (id.empty()) return ErrorReply(400, "invalid_request", "\"" + op + "\" needs a \"session\" string");
    if (op == "session.append") return service->AppendFrames(id, request, client);
    if (op == "session.bvh") return service->SessionBvh(id, request, client);
    if (op == "session.people") return service->SessionPeople(id, client);
    if (op == "session.close") return service->CloseSession(id, client);
  }
  return ErrorReply(400, "invalid_request",
                    "unknown op \"" + op.substr(0, 64) + "\" (" + proto::ZmqOperationList() + ")");
}

}  // namespace

bool ZmqFront::UnreadReplies::Admits(const std::string& peer) const {
  MutexLock lock(&mutex_);
  const auto it = by_peer_.find(peer);
  return total_ < max_total_ && (it == by_peer_.end() || it->second < max_per_peer_);
}

zmq::message_t ZmqFront::UnreadReplies::Message(const std::string& peer, std::string reply) {
  auto held = std::make_unique<Held>(Held{peer, std::move(reply)});
  void* data = held->reply.data();  // stays put: the Held is on the heap and never changes
  const size_t size = held->reply.size();
  {
    MutexLock lock(&mutex_);
    by_peer_[peer] += size;
    total_ += size;
    held_.emplace(data, std::move(held));
  }
  return zmq::message_t(data, size, &UnreadReplies::Free, this);
}

void ZmqFront::UnreadReplies::Free(void* data, void* hint) {
  UnreadReplies& ledger = *static_cast<UnreadReplies*>(hint);
  std::unique_ptr<Held> held;  // freed after the lock is given back
  MutexLock lock(&ledger.mutex_);
  const auto it = ledger.held_.find(data);
  if (it == ledger.held_.end()) return;  // not a message of Message()
  held = std::move(it->second);
  ledger.held_.erase(it);
  ledger.total_ -= held->reply.size();
  if (const auto p = ledger.by_peer_.find(held->peer); p != ledger.by_peer_.end() &&
                                                       (p->second -= held->reply.size()) == 0) {
    ledger.by_peer_.erase(p);
  }
}

size_t ZmqFront::UnreadReplies::total() const {
  MutexLock lock(&mutex_);
  return total_;
}

ZmqFront::Outbox::Outbox() : fd_(eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {}

ZmqFront::Outbox::~Outbox() {
  MutexLock lock(&mutex_);  // a completion that still holds it has finished writing
  if (fd_ >= 0) close(fd_);
}

void ZmqFront::Outbox::Put(Outgoing reply) {
  MutexLock lock(&mutex_);
  replies_.push_back(std::move(reply));
  Wake();
}

void ZmqFront::Outbox::Queue(Outgoing reply) {
  MutexLock lock(&mutex_);
  replies_.push_back(std::move(reply));
}

void ZmqFront::Outbox::Flush() {
  MutexLock lock(&mutex_);
  if (!replies_.empty()) Wake();
}

void ZmqFront::Outbox::RunBy(std::thread::id io_thread) {
  MutexLock lock(&mutex_);
  io_thread_ = io_thread;
}

void ZmqFront::Outbox::Wake() {
  if (woken_) return;  // not taken since: the eventfd is readable already
  if (std::this_thread::get_id() == io_thread_) return;  // it takes the replies before it polls again
  woken_ = true;
  const uint64_t one = 1;
  (void)!write(fd_, &one, sizeof one);  // cannot fail short of 2^64 - 1 wake-ups unread
}

std::vector<ZmqFront::Outgoing> ZmqFront::Outbox::Take() {
  std::vector<Outgoing> taken;
  MutexLock lock(&mutex_);
  taken.swap(replies_);
  if (!woken_) return taken;  // the eventfd was not written: no system call to read it
  woken_ = false;
  uint64_t count = 0;
  (void)!read(fd_, &count, sizeof count);
  return taken;
}

ZmqFront::ZmqFront(Service* service, Metrics* metrics, Logger* log)
    : service_(service), metrics_(metrics), log_(log), unread_(service->options().max_unread_zmq_bytes), context_(1),
      front_(context_, zmq::socket_type::router) {
  // Messages far larger than the body limit are cut off by libzmq itself
  // (the peer is disconnected); those just over it get a JSON error.
  const size_t limit = service->options().max_body_bytes;
  front_.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(2 * limit + 4096));
  front_.set(zmq::sockopt::linger, 1000);
  front_.set(zmq::sockopt::sndhwm, 100000);
}

ZmqFront::~ZmqFront() {
  {
    MutexLock lock(&mutex_);
    workers_stop_ = true;
  }
  work_ready_.SignalAll();
  for (std::thread& t : workers_) t.join();
}

Status ZmqFront::Bind(const std::string& endpoint) {
  if (outbox_.fd() < 0) return Status::Unavailable("cannot create the ZeroMQ front's eventfd");
  std::string bind_to = endpoint;
  if (bind_to.ends_with(":0")) bind_to.replace(bind_to.size() - 1, 1, "*");
  try {
    front_.bind(bind_to);
  } catch (const zmq::error_t& e) {
    return Status::Unavailable("cannot bind ZeroMQ to '" + endpoint + "': " + e.what());
  }
  endpoint_ = front_.get(zmq::sockopt::last_endpoint);
  for (int i = 0; i < service_->options().zmq_threads; ++i) {
    workers_.emplace_back([this] {
      NameThisThread("mn-zmq-work");
      WorkerLoop();
    });
  }
  return Status::Ok();
}

ZmqFront::Read ZmqFront::ReadRequest(std::string_view payload, const std::string& address) {
  Read r;
  if (payload.size() > service_->options().max_body_bytes) {
    r.refused = ErrorReply(413, "body_too_large",
                           "the message holds " + std::to_string(payload.size()) + " bytes; the limit is " +
                               std::to_string(service_->options().max_body_bytes));
    return r;
  }
  if ((r.refused = service_->ParseRequest(payload, "message", &r.body))) return r;
  if (!r.body.is_object()) {
    r.refused = ErrorReply(400, "invalid_request", "the message must be a JSON object");
    return r;
  }
  if (const auto i = r.body.find("id"); i != r.body.end()) {
    // ParseJson bounds the nesting (kMaxJsonDepth), so dumping cannot overflow the stack.
    if (Dump(*i).size() > kMaxIdBytes) {
      r.refused = ErrorReply(400, "invalid_request", "\"id\" is longer than " + std::to_string(kMaxIdBytes) + " bytes");
      return r;
    }
    r.id = *i;
  }
  const auto op = r.body.find("op");
  if (op == r.body.end() || !op->is_string()) {
    r.refused = ErrorReply(400, "invalid_request", "missing \"op\" string (e.g. \"estimate\")");
    return r;
  }
  r.op = op->get<std::string>();
  const proto::Operation* row = proto::FindZmqOperation(r.op);
  if (row) r.route = r.op;  // unknown names never become metric labels
  if (!row || row->needs_key) {
    const auto key = r.body.find("key");
    const std::string presented = key != r.body.end() && key->is_string() ? key->get<std::string>() : "";
    r.refused = service_->Admit(presented, address, &r.client);
  }
  return r;
}

Reply ZmqFront::Answer(const Read& r) { return r.refused ? *r.refused : Dispatch(service_, r.op, r.body, r.client); }

std::string ZmqFront::Finish(const json& id, const std::string& route, Reply reply, Clock::time_point start) {
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  metrics_->CountRequest("zmq", route, reply.status, seconds);
  if (reply.status >= 400) metrics_->CountError("zmq", route, reply.error_code());
  return ReplyMessage(id, std::move(reply));
}

std::string ZmqFront::Handle(const std::string& payload, const std::string& address, std::string* route, int* status,
                             std::string* error_code) {
  const Read r = ReadRequest(payload, address);
  Reply reply = Answer(r);
  *route = r.route;
  *status = reply.status;
  *error_code = reply.error_code();
  return ReplyMessage(r.id, std::move(reply));
}

void ZmqFront::WorkerLoop() {
  while (true) {
    Job job;
    std::deque<Job>::iterator next;
    {
      MutexLock lock(&mutex_);
      for (next = NextJob(); !workers_stop_ && next == jobs_.end(); next = NextJob()) work_ready_.Wait(&mutex_);
      if (jobs_.empty()) return;
      if (next == jobs_.end()) next = jobs_.begin();  // stopping: the rest, in order
      job = std::move(*next);
      jobs_.erase(next);
      ++working_by_peer_[job.envelope[0].to_string()];
    }
    Outgoing out;
    for (zmq::message_t& e : job.envelope) out.parts.push_back(std::move(e));
    const std::string peer = out.parts[0].to_string();
    struct Done {  // the peer's count of requests being worked on, down again however this one ends
      ZmqFront* front;
      const std::string& peer;
      ~Done() {
        {
          MutexLock lock(&front->mutex_);
          if (const auto it = front->working_by_peer_.find(peer); it != front->working_by_peer_.end() && --it->second == 0) {
            front->working_by_peer_.erase(it);
          }
        }
        front->work_ready_.SignalAll();
      }
    } done{this, peer};
    if (!unread_.Admits(peer)) {
      CountUnread();
      outbox_.Put(Outgoing{});  // no parts: the I/O thread counts it done, sends nothing
      continue;
    }
    if (!job.read) job.read = ReadRequest(job.payload, job.address);
    const Read& r = *job.read;
    std::string reply = Finish(r.id, r.route, Answer(r), job.start);
    job = Job{};  // the request's memory and budget, released before the reply waits to be read
    out.parts.push_back(unread_.Message(peer, std::move(reply)));
    outbox_.Put(std::move(out));
  }
}

std::deque<ZmqFront::Job>::iterator ZmqFront::NextJob() {
  const int per_peer = std::max(1, service_->options().zmq_threads - 1);
  for (auto job = jobs_.begin(); job != jobs_.end(); ++job) {  // a loop, not a lambda: the analysis sees mutex_ held
    const auto it = working_by_peer_.find(job->envelope[0].to_string());
    if (it == working_by_peer_.end() || it->second < per_peer) return job;
  }
  return jobs_.end();
}

void ZmqFront::SendReply(std::vector<zmq::message_t>& envelope, const std::string& reply) {
  std::vector<zmq::message_t> parts;
  for (zmq::message_t& e : envelope) parts.push_back(std::move(e));
  parts.emplace_back(reply.data(), reply.size());
  zmq::send_multipart(front_, parts, zmq::send_flags::dontwait);
}

void ZmqFront::ReadMessages() {
  int reads = 0;
  for (std::vector<zmq::message_t> parts; reads < kMaxReadsPerWake &&
                                          zmq::recv_multipart(front_, std::back_inserter(parts), zmq::recv_flags::dontwait);
       parts.clear(), ++reads) {
    Accept(std::move(parts));
  }
}

void ZmqFront::Accept(std::vector<zmq::message_t> parts) {
  const auto start = Clock::now();
  // parts: [identity, request] from a DEALER, [identity, "", request] from a REQ.
  std::vector<zmq::message_t> envelope = Envelope(parts);
  if (parts.size() != envelope.size() + 1) {
    const Reply r = ErrorReply(400, "invalid_message",
                               "expected one message part holding a JSON request after the envelope, got " +
                                   std::to_string(parts.size() - envelope.size()));
    SendReply(envelope, Finish(nullptr, "invalid", r, start));
    return;
  }
  if (!unread_.Admits(envelope[0].to_string())) {
    CountUnread();
    return;
  }
  ByteBudget::Reservation reservation = service_->request_bytes().Open();
  size_t queued = estimates_.size();
  {
    MutexLock lock(&mutex_);
    queued += jobs_.size();
  }
  if (queued >= kMaxQueuedRequests || !reservation.Grow(parts.back().size())) {
    Reply busy = ErrorReply(503, "server_busy", "too many requests queued (count or bytes); retry later");
    busy.retry_after_s = 1;
    SendReply(envelope, Finish(nullptr, "invalid", std::move(busy), start));
    return;
  }
  // The peer's IP address (libzmq's metadata on TCP messages); "zmq" otherwise.
  const char* peer = parts.back().gets("Peer-Address");
  Job job{std::move(envelope), "", peer ? peer : "zmq", std::move(reservation), std::nullopt, start};
  if (parts.back().size() > kReadOnIoThreadBytes) {
    job.payload = parts.back().to_string();
  } else {
    job.read = ReadRequest(parts.back().to_string_view(), job.address);
    const Read& r = *job.read;
    if (r.refused || AnsweredAtOnce(r.op)) {
      SendReply(job.envelope, Finish(r.id, r.route, Answer(r), start));
      return;
    }
    if (r.op == "estimate" && service_->options().batching.enabled) {
      estimates_.push_back(std::move(job));
      ++in_flight_;
      return;
    }
  }
  MutexLock lock(&mutex_);
  jobs_.push_back(std::move(job));
  ++in_flight_;
  work_ready_.Signal();
}

void ZmqFront::StartEstimates() {
  const BatchingOptions& batching = service_->options().batching;
  const int window = kEstimateWindowBatches * batching.max_batch_frames * std::max(1, batching.workers);
  const int per_peer = std::max(1, window - batching.max_batch_frames);
  for (auto job = estimates_.begin(); job != estimates_.end() && estimate_frames_ < window;) {
    const int frames = FramesOf(job->read->body);
    if (estimate_frames_ > 0 && estimate_frames_ + frames > window) break;
    const std::string peer = job->envelope[0].to_string();
    const auto held = estimate_frames_by_peer_.find(peer);
    if (held != estimate_frames_by_peer_.end() && held->second + frames > per_peer) {
      ++job;  // its peer has its share in the batcher: others go first
      continue;
    }
    Job next = std::move(*job);
    job = estimates_.erase(job);
    if (!unread_.Admits(peer)) {
      CountUnread();
      --in_flight_;
      continue;
    }
    estimate_frames_ += frames;
    estimate_frames_by_peer_[peer] += frames;
    StartEstimate(std::move(next), frames);
  }
}

void ZmqFront::StartEstimate(Job job, int frames) {
  // What the completion needs, shared by the std::function that carries it.
  struct Pending {
    Job job;
    std::string peer;
    int frames;
  };
  auto pending = std::make_shared<Pending>(Pending{std::move(job), "", frames});
  pending->peer = pending->job.envelope[0].to_string();
  const json request = std::move(pending->job.read->body);
  service_->StartEstimate(request, [this, pending](Reply reply) {
    Job& job = pending->job;
    std::string message = Finish(job.read->id, job.read->route, std::move(reply), job.start);
    Outgoing out{{}, pending->peer, pending->frames};
    for (zmq::message_t& e : job.envelope) out.parts.push_back(std::move(e));
    out.parts.push_back(unread_.Message(pending->peer, std::move(message)));
    job = Job{};  // the request's budget, released before the reply waits to be read
    outbox_.Queue(std::move(out));  // the batcher flushes the outbox after its batch's last reply
  }, &outbox_);
}

void ZmqFront::SendReplies() {
  for (Outgoing& reply : outbox_.Take()) {
    // A gone peer's reply is dropped; no parts: a request dropped because its peer does not read.
    if (!reply.parts.empty()) zmq::send_multipart(front_, reply.parts, zmq::send_flags::dontwait);
    --in_flight_;
    if (reply.estimate_frames == 0) continue;
    estimate_frames_ -= reply.estimate_frames;
    if (const auto it = estimate_frames_by_peer_.find(reply.peer);
        it != estimate_frames_by_peer_.end() && (it->second -= reply.estimate_frames) <= 0) {
      estimate_frames_by_peer_.erase(it);
    }
  }
}

void ZmqFront::CountUnread() {
  metrics_->CountRequest("zmq", "unread", 503, 0);
  metrics_->CountError("zmq", "unread", "reply_backlog");
}

void ZmqFront::RefuseWaiting() {
  const std::string refusal = ReplyMessage(nullptr, ErrorReply(503, "shutting_down", "the server is shutting down"));
  std::deque<Job> queued;
  {
    MutexLock lock(&mutex_);
    queued.swap(jobs_);
  }
  for (std::deque<Job>* waiting : {&queued, &estimates_}) {
    for (Job& job : *waiting) {
      SendReply(job.envelope, refusal);
      --in_flight_;
    }
    waiting->clear();
  }
  // Requests a client sent before the stop may still be on their way through
  // TCP and libzmq: refuse what arrives until the socket has been quiet for
  // kStopQuietMs, so that none goes unanswered (at most kStopDrainMs, so that
  // a client that keeps sending cannot hold the stop).
  const auto until = Clock::now() + std::chrono::milliseconds(kStopDrainMs);
  do {
    for (std::vector<zmq::message_t> parts;
         zmq::recv_multipart(front_, std::back_inserter(parts), zmq::recv_flags::dontwait); parts.clear()) {
      std::vector<zmq::message_t> envelope = Envelope(parts);
      SendReply(envelope, refusal);
    }
    std::vector<zmq::pollitem_t> items = {{front_.handle(), 0, ZMQ_POLLIN, 0}};
    if (zmq::poll(items, std::chrono::milliseconds(kStopQuietMs)) == 0) break;
  } while (Clock::now() < until);
}

void ZmqFront::Run() {
  outbox_.RunBy(std::this_thread::get_id());
  bool accepting = true;
  while (true) {
    if (stopping_ && accepting) {
      accepting = false;
      RefuseWaiting();
      log_->Log(LogLevel::kInfo, "zmq_draining", {{"in_flight", in_flight_}});
    }
    if (!accepting && in_flight_ == 0) break;
    std::vector<zmq::pollitem_t> items = {{nullptr, outbox_.fd(), ZMQ_POLLIN, 0}};
    if (accepting) items.push_back({front_.handle(), 0, ZMQ_POLLIN, 0});
    zmq::poll(items, std::chrono::milliseconds(kPollMs));
    SendReplies();
    if (!accepting) continue;
    const bool readable = items[1].revents & ZMQ_POLLIN;
    if (!readable && estimates_.empty()) continue;
    if (readable) ReadMessages();
    {
      // Every estimate read in this wake-up goes to the batcher before a
      // batch starts; a lone one may run on this thread at once
      // (BatchingEstimator::Submit), its reply then waiting in the outbox.
      std::vector<BatchingEstimator::Hold> hold;
      if (estimates_.size() > 1) hold = service_->HoldBatches();
      StartEstimates();
    }
    SendReplies();
  }
  front_.close();
}

}  // namespace mocapnet::server
