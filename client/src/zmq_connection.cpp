#include "zmq_connection.h"

#include <algorithm>
#include <atomic>
#include <poll.h>
#include <zmq_addon.hpp>

#include "mocapnet/keypoint_json.h"

namespace mocapnet::client {

namespace {

// One context (one I/O thread) for every connection of the process.
std::shared_ptr<zmq::context_t> SharedContext() {
  static std::mutex mutex;
  static std::weak_ptr<zmq::context_t> shared;
  std::lock_guard<std::mutex> lock(mutex);
  std::shared_ptr<zmq::context_t> context = shared.lock();
  if (!context) {
    context = std::make_shared<zmq::context_t>(1);
    shared = context;
  }
  return context;
}

// The reply message, moved into the Reply (its "bvh" or "text" field moved into `text`).
Reply ReadReply(nlohmann::json message) {
  Reply r;
  r.status = message.value("status", 0);
  r.body = std::move(message);
  for (const char* text : {"bvh", "text"}) {
    if (const auto it = r.body.find(text); it != r.body.end() && it->is_string()) {
      r.text = std::move(it->get_ref<std::string&>());
      r.body.erase(it);
    }
  }
  return r;
}

}  // namespace

ZmqConnection::ZmqConnection(const Endpoint& endpoint, const ClientOptions& options)
    : Connection(endpoint, options), context_(SharedContext()), socket_(*context_, zmq::socket_type::dealer),
      monitor_(*context_, zmq::socket_type::pair) {
  socket_.set(zmq::sockopt::linger, 0);
  socket_.set(zmq::sockopt::immediate, 1);
  socket_.set(zmq::sockopt::sndtimeo, static_cast<int>(options.connect_timeout.count()));
  socket_.set(zmq::sockopt::reconnect_ivl, 100);
  // A name never used before: a closed socket's monitor endpoint is released asynchronously.
  static std::atomic<std::uint64_t> monitors{0};
  const std::string monitor = "inproc://mocapnet-client-monitor-" + std::to_string(++monitors);
  zmq_socket_monitor(socket_.handle(), monitor.c_str(), ZMQ_EVENT_DISCONNECTED);
  monitor_.set(zmq::sockopt::linger, 0);
  monitor_.connect(monitor);
  socket_.connect("tcp://" + endpoint.host + ":" + std::to_string(endpoint.port));
}

std::string ZmqConnection::Message(const Request& request, std::uint64_t id) const {
  std::string m = "{\"op\":" + nlohmann::json(request.op).dump() + ",\"id\":" + std::to_string(id);
  if (!request.session.empty()) m += ",\"session\":" + nlohmann::json(request.session).dump();
  const size_t open = request.body.find('{');
  const std::string rest = open == std::string::npos ? "}" : request.body.substr(open + 1);
  const bool empty = rest.find_first_not_of(" \t\r\n") == rest.find('}');
  return m + (empty ? "}" : "," + rest);
}

bool ZmqConnection::Disconnected() {
  bool dropped = false;
  for (std::vector<zmq::message_t> event;
       zmq::recv_multipart(monitor_, std::back_inserter(event), zmq::recv_flags::dontwait); event.clear()) {
    dropped = true;  // only ZMQ_EVENT_DISCONNECTED is monitored
  }
  return dropped;
}

Exchange ZmqConnection::AwaitReply(std::uint64_t id, std::chrono::steady_clock::time_point deadline,
                                   const std::string& where) {
  Exchange e;
  // A receive that finds nothing leaves a socket's descriptor (ZMQ_FD)
  // readable exactly when something new arrives for it (the monitor was
  // drained before the request was sent), so one poll(2) waits for the reply
  // and for a dropped connection without zmq_poll's extra passes over both
  // sockets (a system call or two each, costly in a VM).
  const int socket_fd = socket_.get(zmq::sockopt::fd), monitor_fd = monitor_.get(zmq::sockopt::fd);
  while (true) {
    std::vector<zmq::message_t> parts;
    if (zmq::recv_multipart(socket_, std::back_inserter(parts), zmq::recv_flags::dontwait)) {
      if (parts.empty()) continue;
      Result<nlohmann::json> parsed = ParseJson(parts.back().to_string_view(), "reply");  // fast for small replies; bounded nesting
      if (!parsed.ok() || !parsed->is_object()) continue;  // not a reply of the protocol
      nlohmann::json& message = *parsed;
      if (message.value("id", nlohmann::json()) != nlohmann::json(id)) {
        // A late reply to an earlier request that timed out. A null id is the
        // server's answer to a message it could not read: this one's.
        if (!message["id"].is_null()) continue;
      }
      e.reply = ReadReply(std::move(message));
      return e;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      e.error = TransportError::kTimedOut;
      e.error_text = "no reply from " + where + " within " + std::to_string(options().timeout.count()) + " ms";
      return e;
    }
    pollfd fds[2] = {{socket_fd, POLLIN, 0}, {monitor_fd, POLLIN, 0}};
    ::poll(fds, 2, static_cast<int>(std::min<std::int64_t>(left.count(), 1 << 30)));  // EINTR: round again
    if (fds[1].revents & POLLIN && Disconnected()) {
      e.error = TransportError::kConnectionLost;
      e.error_text = "connection to " + where + " lost before the reply";
      return e;
    }
  }
}

Exchange ZmqConnection::Attempt(const Request& request) {
  const std::string where = endpoint().url + " (" + request.op + ")";
  Exchange e;
  try {
    Disconnected();  // forget drops before this request
    const std::uint64_t id = next_id_++;
    const std::string message = Message(request, id);
    const auto sent = socket_.send(zmq::buffer(message), zmq::send_flags::none);
    if (!sent) {
      e.error = TransportError::kCannotConnect;
      e.error_text = "cannot connect to " + endpoint().url + ": no ZeroMQ server answered within " +
                     std::to_string(options().connect_timeout.count()) + " ms";
      return e;
    }
    return AwaitReply(id, std::chrono::steady_clock::now() + options().timeout, where);
  } catch (const zmq::error_t& ex) {
    e.error = TransportError::kConnectionLost;
    e.error_text = where + ": " + ex.what();
  }
  return e;
}

}  // namespace mocapnet::client
