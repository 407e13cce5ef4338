#include "zmq_front.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <zmq_addon.hpp>

#include "mocapnet/keypoint_json.h"
#include "mocapnet/proto/operations.h"

namespace mocapnet::server {

namespace {

constexpr size_t kMaxIdBytes = 256;

std::string Dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

std::string ErrorMessage(const json& id, const Reply& r) {
  json body = r.body;
  body["id"] = id;
  body["status"] = r.status;
  return Dump(body);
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

ZmqFront::ZmqFront(Service* service, Metrics* metrics, Logger* log)
    : service_(service), metrics_(metrics), log_(log), unread_(service->options().max_unread_zmq_bytes), context_(1),
      front_(context_, zmq::socket_type::router), replies_(context_, zmq::socket_type::pull) {
  // Messages far larger than the body limit are cut off by libzmq itself
  // (the peer is disconnected); those just over it get a JSON error.
  const size_t limit = service->options().max_body_bytes;
  front_.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(2 * limit + 4096));
  front_.set(zmq::sockopt::linger, 1000);
  front_.set(zmq::sockopt::sndhwm, 100000);
  replies_endpoint_ = "inproc://mocapnet-replies-" + std::to_string(reinterpret_cast<uintptr_t>(this));
  replies_.bind(replies_endpoint_);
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
  std::string bind_to = endpoint;
  if (bind_to.ends_with(":0")) bind_to.replace(bind_to.size() - 1, 1, "*");
  try {
    front_.bind(bind_to);
  } catch (const zmq::error_t& e) {
    return Status::Unavailable("cannot bind ZeroMQ to '" + endpoint + "': " + e.what());
  }
  endpoint_ = front_.get(zmq::sockopt::last_endpoint);
  for (int i = 0; i < service_->options().zmq_threads; ++i) workers_.emplace_back([this, i] { WorkerLoop(i); });
  return Status::Ok();
}

std::string ZmqFront::Handle(const std::string& payload, const std::string& address, std::string* route, int* status,
                             std::string* error_code) {
  json id = nullptr;
  *route = "invalid";
  Reply reply = [&]() -> Reply {
    if (payload.size() > service_->options().max_body_bytes) {
      return ErrorReply(413, "body_too_large",
                        "the message holds " + std::to_string(payload.size()) + " bytes; the limit is " +
                            std::to_string(service_->options().max_body_bytes));
    }
    json request;
    if (std::optional<Reply> refused = service_->ParseRequest(payload, "message", &request)) return *refused;
    if (!request.is_object()) return ErrorReply(400, "invalid_request", "the message must be a JSON object");
    if (const auto i = request.find("id"); i != request.end()) {
      // ParseJson bounds the nesting (kMaxJsonDepth), so dumping cannot overflow the stack.
      if (Dump(*i).size() > kMaxIdBytes) {
        return ErrorReply(400, "invalid_request", "\"id\" is longer than " + std::to_string(kMaxIdBytes) + " bytes");
      }
      id = *i;
    }
    const auto op = request.find("op");
    if (op == request.end() || !op->is_string()) {
      return ErrorReply(400, "invalid_request", "missing \"op\" string (e.g. \"estimate\")");
    }
    const std::string name = op->get<std::string>();
    const proto::Operation* row = proto::FindZmqOperation(name);
    if (row) *route = name;  // unknown names never become metric labels
    std::string client;
    if (!row || row->needs_key) {
      const auto key = request.find("key");
      const std::string presented = key != request.end() && key->is_string() ? key->get<std::string>() : "";
      if (std::optional<Reply> refused = service_->Admit(presented, address, &client)) return *refused;
    }
    return Dispatch(service_, name, request, client);
  }();
  *status = reply.status;
  *error_code = reply.error_code();
  if (reply.retry_after_s > 0) reply.body["retry_after_s"] = reply.retry_after_s;
  if (!reply.content_type.empty()) {
    reply.body[reply.content_type == std::string(kBvhContentType) ? "bvh" : "text"] = reply.file;
  }
  return ErrorMessage(id, reply);
}

void ZmqFront::WorkerLoop(int index) {
  zmq::socket_t out(context_, zmq::socket_type::push);
  out.set(zmq::sockopt::sndhwm, 0);  // never drop a reply
  out.connect(replies_endpoint_);
  (void)index;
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
    std::vector<zmq::message_t> parts;
    for (zmq::message_t& e : job.envelope) parts.push_back(std::move(e));
    const std::string peer = parts[0].to_string();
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
      parts.clear();  // an empty message: the I/O thread counts it done, sends nothing
      parts.emplace_back();
      zmq::send_multipart(out, parts);
      continue;
    }
    const auto start = std::chrono::steady_clock::now();
    std::string route, error_code;
    int status = 0;
    std::string reply = Handle(job.payload, job.address, &route, &status, &error_code);
    job = Job{};  // the request's memory and budget, released before the reply waits to be read
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    metrics_->CountRequest("zmq", route, status, seconds);
    if (status >= 400) metrics_->CountError("zmq", route, error_code);
    parts.push_back(unread_.Message(peer, std::move(reply)));
    zmq::send_multipart(out, parts);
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

void ZmqFront::Accept(std::vector<zmq::message_t> parts) {
  // parts: [identity, request] from a DEALER, [identity, "", request] from a REQ.
  std::vector<zmq::message_t> envelope;
  envelope.push_back(std::move(parts[0]));
  const bool delimited = parts.size() >= 2 && parts[1].size() == 0;
  if (delimited) envelope.emplace_back();
  const size_t expected = delimited ? 3 : 2;
  if (parts.size() != expected) {
    const Reply r = ErrorReply(400, "invalid_message",
                               "expected one message part holding a JSON request after the envelope, got " +
                                   std::to_string(parts.size() - envelope.size()));
    metrics_->CountRequest("zmq", "invalid", 400, 0);
    metrics_->CountError("zmq", "invalid", "invalid_message");
    SendReply(envelope, ErrorMessage(nullptr, r));
    return;
  }
  if (!unread_.Admits(envelope[0].to_string())) {
    CountUnread();
    return;
  }
  MutexLock lock(&mutex_);
  ByteBudget::Reservation reservation = service_->request_bytes().Open();
  if (jobs_.size() >= kMaxQueuedRequests || !reservation.Grow(parts.back().size())) {
    metrics_->CountRequest("zmq", "invalid", 503, 0);
    metrics_->CountError("zmq", "invalid", "server_busy");
    Reply busy = ErrorReply(503, "server_busy", "too many requests queued (count or bytes); retry later");
    busy.body["retry_after_s"] = 1;
    SendReply(envelope, ErrorMessage(nullptr, busy));
    return;
  }
  // The peer's IP address (libzmq's metadata on TCP messages); "zmq" otherwise.
  const char* peer = parts.back().gets("Peer-Address");
  jobs_.push_back(Job{std::move(envelope), parts.back().to_string(), peer ? peer : "zmq", std::move(reservation)});
  ++in_flight_;
  work_ready_.Signal();
}

void ZmqFront::CountUnread() {
  metrics_->CountRequest("zmq", "unread", 503, 0);
  metrics_->CountError("zmq", "unread", "reply_backlog");
}

void ZmqFront::RefuseWaiting() {
  const std::string refusal = ErrorMessage(nullptr, ErrorReply(503, "shutting_down", "the server is shutting down"));
  std::deque<Job> queued;
  {
    MutexLock lock(&mutex_);
    queued.swap(jobs_);
  }
  for (Job& job : queued) {
    SendReply(job.envelope, refusal);
    --in_flight_;
  }
  // Requests a client sent before the stop may still be on their way through
  // TCP and libzmq: refuse what arrives until the socket has been quiet for
  // kStopQuietMs, so that none goes unanswered (at most kStopDrainMs, so that
  // a client that keeps sending cannot hold the stop).
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(kStopDrainMs);
  do {
    for (std::vector<zmq::message_t> parts;
         zmq::recv_multipart(front_, std::back_inserter(parts), zmq::recv_flags::dontwait); parts.clear()) {
      std::vector<zmq::message_t> envelope;
      envelope.push_back(std::move(parts[0]));
      if (parts.size() >= 2 && parts[1].size() == 0) envelope.emplace_back();
      SendReply(envelope, refusal);
    }
    std::vector<zmq::pollitem_t> items = {{front_.handle(), 0, ZMQ_POLLIN, 0}};
    if (zmq::poll(items, std::chrono::milliseconds(kStopQuietMs)) == 0) break;
  } while (std::chrono::steady_clock::now() < until);
}

void ZmqFront::Run() {
  bool accepting = true;
  while (true) {
    if (stopping_ && accepting) {
      accepting = false;
      RefuseWaiting();
      log_->Log(LogLevel::kInfo, "zmq_draining", {{"in_flight", in_flight_}});
    }
    if (!accepting && in_flight_ == 0) break;
    std::vector<zmq::pollitem_t> items = {{replies_.handle(), 0, ZMQ_POLLIN, 0}};
    if (accepting) items.push_back({front_.handle(), 0, ZMQ_POLLIN, 0});
    zmq::poll(items, std::chrono::milliseconds(50));
    for (std::vector<zmq::message_t> reply;
         zmq::recv_multipart(replies_, std::back_inserter(reply), zmq::recv_flags::dontwait); reply.clear()) {
      // A gone peer's reply is dropped; an empty last part is a request
      // dropped because its peer does not read (WorkerLoop).
      if (reply.back().size() > 0) zmq::send_multipart(front_, reply, zmq::send_flags::dontwait);
      --in_flight_;
    }
    if (!accepting || !(items[1].revents & ZMQ_POLLIN)) continue;
    for (std::vector<zmq::message_t> parts;
         zmq::recv_multipart(front_, std::back_inserter(parts), zmq::recv_flags::dontwait); parts.clear()) {
      Accept(std::move(parts));
    }
  }
  front_.close();
}

}  // namespace mocapnet::server
