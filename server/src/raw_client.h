// Raw HTTP on loopback for the hardening tests and mocapnet-abuse: a client
// that writes exactly the bytes an attacker (or a careless client) would and
// parses the replies itself, every read bounded in time.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <zmq.hpp>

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
    while (std::chrono::steady_clock::now() < deadline) {
      if (!Fill(deadline)) return std::chrono::steady_clock::now() < deadline;
    }
    return false;
  }

 private:
  static std::string Lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
  }
  bool Fill(std::chrono::steady_clock::time_point deadline) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
    pollfd p{fd_, POLLIN, 0};
    if (left <= 0 || ::poll(&p, 1, static_cast<int>(left)) <= 0) return false;
    char chunk[65536];
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
    if (n <= 0) return false;
    buffer_.append(chunk, n);
    return true;
  }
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
