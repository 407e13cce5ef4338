// Raw clients on loopback for the hardening and budget tests and
// mocapnet-abuse: an HTTP client that writes exactly the bytes an attacker
// (or a careless client) would and parses the replies itself, ZeroMQ
// DEALERs that read their replies (bounded) or never do, and the frames
// they send. Every read is bounded in time; nothing here depends on GoogleTest
// (mocapnet-abuse is a program of its own), so failures are values (status
// 0, a null JSON reply), never aborts.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>
#include <zmq.hpp>
#include <zmq_addon.hpp>

namespace mocapnet::server::testing {

using nlohmann::json;

// The error code of a JSON reply (ZeroMQ or HTTP), or "".
inline std::string ErrorCode(const json& reply) {
  return reply.is_object() && reply.contains("error") ? reply["error"].value("code", "") : "";
}

struct RawReply {
  int status = 0;
  std::string headers, body;
  json Json() const { return json::parse(body, nullptr, false); }
  std::string code() const {
    return ErrorCode(Json());
  }
};

// A TCP client on loopback that writes raw bytes and parses replies itself.
// `from` is the local address to connect from (any 127.x.y.z is loopback),
// so a test can be an attacker and a normal client at once.
class Raw {
 public:
  // `receive_buffer` > 0: the socket's SO_RCVBUF, set before connecting so
  // that the window it offers stays that small (a reader that lags).
  explicit Raw(int port, const char* from = "127.0.0.1", int receive_buffer = 0) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    if (receive_buffer > 0) ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof receive_buffer);
    sockaddr_in local{};
    local.sin_family = AF_INET;
    inet_pton(AF_INET, from, &local.sin_addr);
    const bool bound = ::bind(fd_, reinterpret_cast<sockaddr*>(&local), sizeof local) == 0;
    sockaddr_in server{};
    server.sin_family = AF_INET;
    server.sin_port = htons(port);
    inet_pton(AF_INET, "127.0.0.1", &server.sin_addr);
    connected_ = bound && ::connect(fd_, reinterpret_cast<sockaddr*>(&server), sizeof server) == 0;
  }
  ~Raw() { ::close(fd_); }
  Raw(const Raw&) = delete;
  Raw& operator=(const Raw&) = delete;
  bool connected() const { return connected_; }

  // False once the server closed or reset the connection.
  bool Send(std::string_view bytes) {
    while (!bytes.empty()) {
      const ssize_t n = ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL);
      if (n <= 0) return false;
      bytes.remove_prefix(n);
    }
    return true;
  }
  void HalfClose() { ::shutdown(fd_, SHUT_WR); }

  // The next reply (status 0 if none came within `timeout`).
  RawReply Read(std::chrono::milliseconds timeout = std::chrono::milliseconds(10000)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    RawReply r;
    size_t head_end;
    while ((head_end = buffer_.find("\r\n\r\n")) == std::string::npos) {
      if (!Fill(deadline)) return r;
    }
    r.headers = buffer_.substr(0, head_end);
    r.status = std::atoi(r.headers.c_str() + 9);
    size_t length = 0;
    if (const size_t at = Lower(r.headers).find("content-length:"); at != std::string::npos) {
      length = std::stoul(r.headers.substr(at + 15));
    }
    buffer_.erase(0, head_end + 4);
    while (buffer_.size() < length) {
      if (!Fill(deadline)) return RawReply{};
    }
    r.body = buffer_.substr(0, length);
    buffer_.erase(0, length);
    return r;
  }
  // Reads until `done(everything read so far)` holds, the server closes or
  // `timeout` passes; returns everything read (and keeps it).
  template <typename Done>
  const std::string& ReadUntil(Done done, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!done(buffer_) && Fill(deadline)) {
    }
    return buffer_;
  }

  // Whether the server closed the connection within `timeout`.
  bool ClosedWithin(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    Filled filled;
    while ((filled = Receive(deadline)) == Filled::kData) {
    }
    return filled == Filled::kClosed;
  }

 private:
  static std::string Lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
  }
  // What one wait for bytes ended with: bytes appended to buffer_, the
  // deadline, or the connection closed (or failed).
  enum class Filled { kData, kTimedOut, kClosed };
  Filled Receive(std::chrono::steady_clock::time_point deadline) {
    // Rounded up, so that a wait of less than a millisecond is not taken for the deadline.
    const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
    pollfd p{fd_, POLLIN, 0};
    if (left <= 0) return Filled::kTimedOut;
    const int ready = ::poll(&p, 1, static_cast<int>(left));
    if (ready == 0) return Filled::kTimedOut;
    if (ready < 0) return errno == EINTR ? Receive(deadline) : Filled::kClosed;
    char chunk[65536];
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
    if (n <= 0) return Filled::kClosed;
    buffer_.append(chunk, n);
    return Filled::kData;
  }
  bool Fill(std::chrono::steady_clock::time_point deadline) { return Receive(deadline) == Filled::kData; }
  int fd_ = -1;
  bool connected_ = false;
  std::string buffer_;
};

// A POST of JSON; `headers` are more header lines, each ending in CRLF.
inline std::string Post(const std::string& path, const std::string& body, const std::string& headers = "") {
  return "POST " + path + " HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n" + headers +
         "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
}

inline std::string Chunked(const std::string& body, size_t chunk) {
  std::string out;
  char size[32];
  for (size_t at = 0; at < body.size(); at += chunk) {
    const std::string part = body.substr(at, chunk);
    std::snprintf(size, sizeof size, "%zx\r\n", part.size());
    out += size + part + "\r\n";
  }
  return out + "0\r\n\r\n";
}

// A ZeroMQ DEALER that reads its replies, every receive bounded by `timeout`.
class RawDealer {
 public:
  explicit RawDealer(const std::string& endpoint, std::chrono::milliseconds timeout = std::chrono::milliseconds(20000))
      : socket_(context_, zmq::socket_type::dealer) {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.set(zmq::sockopt::rcvtimeo, static_cast<int>(timeout.count()));
    socket_.connect(endpoint);
  }
  void Send(const std::string& text) { socket_.send(zmq::buffer(text), zmq::send_flags::none); }
  // The reply's JSON (its last part); null if none came within the timeout,
  // a discarded value if it is not JSON.
  json Receive() {
    std::vector<zmq::message_t> parts;
    const auto got = zmq::recv_multipart(socket_, std::back_inserter(parts));
    return got && !parts.empty() ? json::parse(parts.back().to_string(), nullptr, false) : json();
  }

 private:
  zmq::context_t context_;
  zmq::socket_t socket_;
};

// `count` BODY25 frames of a figure whose points move from frame to frame
// (frame numbers first .. first + count - 1; every value a 3-digit integer
// or 0.9, so a frame's JSON has the same size whatever its number), with
// `hands` both OpenPose hands as well.
inline json MovingFrames(int count, int first = 0, bool hands = false) {
  json frames = json::array();
  for (int f = first; f < first + count; ++f) {
    json body = json::array();
    for (int p = 0; p < 25; ++p) body.insert(body.end(), {300 + 3 * p + (f % 30), 100 + 12 * p + (f % 7), 0.9});
    json frame = {{"body", body}};
    if (hands) {
      json hand = json::array();
      for (int k = 0; k < 21; ++k) hand.insert(hand.end(), {280 + k + (f % 30), 300 + k + (f % 7), 0.8});
      frame["left_hand"] = hand;
      frame["right_hand"] = hand;
    }
    frames.push_back(std::move(frame));
  }
  return frames;
}

// A ZeroMQ DEALER that never reads its replies (and takes as few as it can).
struct DeafDealer {
  explicit DeafDealer(const std::string& endpoint) : socket(context, zmq::socket_type::dealer) {
    socket.set(zmq::sockopt::rcvhwm, 1);
    socket.set(zmq::sockopt::rcvbuf, 4096);
    socket.set(zmq::sockopt::linger, 0);
    socket.connect(endpoint);
  }
  void Send(const std::string& text) { socket.send(zmq::buffer(text), zmq::send_flags::none); }
  zmq::context_t context;
  zmq::socket_t socket;
};

// A memory figure of /proc/PID/status ("VmRSS:", "VmHWM:"), MB; PID "self" for this process.
inline double ProcStatusMb(const std::string& pid, const char* field) {
  std::ifstream in("/proc/" + pid + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.starts_with(field)) return std::stod(line.substr(std::strlen(field))) / 1024.0;
  }
  return 0;
}
// Starts VmHWM (peak resident memory) again from the current VmRSS.
inline void ResetPeakRss(const std::string& pid) { std::ofstream("/proc/" + pid + "/clear_refs") << "5"; }

}  // namespace mocapnet::server::testing
