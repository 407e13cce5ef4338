#include "http_wire.h"

#include <poll.h>
#include <sys/socket.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <string_view>
#include <vector>

namespace mocapnet::server {

namespace {

using Clock = std::chrono::steady_clock;

constexpr std::chrono::milliseconds kPollSlice{100};  // how often a wait looks at `stopping`
constexpr size_t kReceiveChunk = 64 << 10;
constexpr size_t kMaxChunkLine = 1024;  // "<hex size>[;extensions]"
// How long a body waits for the request budget before 503 server_busy.
constexpr std::chrono::milliseconds kBudgetWait{1000};

constexpr const char* kMethods[] = {"GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"};

WireError Refuse(int status, const char* code, std::string message) { return WireError{status, code, std::move(message)}; }

std::string_view Trim(std::string_view s) {
  const size_t a = s.find_first_not_of(" \t");
  if (a == std::string_view::npos) return {};
  return s.substr(a, s.find_last_not_of(" \t") - a + 1);
}

bool EqualsIgnoringCase(std::string_view a, std::string_view b) {
  return a.size() == b.size() &&
         std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) { return std::tolower(x) == std::tolower(y); });
}

bool IsToken(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isalnum(c) || std::strchr("!#$%&'*+-.^_`|~", c) != nullptr;
  });
}

// The lines of a head (LF or CRLF line ends), without the blank last line.
std::vector<std::string_view> Lines(std::string_view head) {
  std::vector<std::string_view> lines;
  while (!head.empty()) {
    const size_t nl = head.find('\n');
    std::string_view line = head.substr(0, nl);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty()) break;
    lines.push_back(line);
    head.remove_prefix(nl == std::string_view::npos ? head.size() : nl + 1);
  }
  return lines;
}

// Where the head ends (just after its blank line), or npos.
size_t HeadEnd(const std::string& s) {
  for (size_t nl = s.find('\n'); nl != std::string::npos; nl = s.find('\n', nl + 1)) {
    if (nl + 1 < s.size() && s[nl + 1] == '\n') return nl + 2;
    if (nl + 2 < s.size() && s[nl + 1] == '\r' && s[nl + 2] == '\n') return nl + 3;
  }
  return std::string::npos;
}

std::optional<WireError> ParseRequestLine(std::string_view line, std::string* method) {
  const size_t a = line.find(' '), b = line.rfind(' ');
  if (a == std::string_view::npos || a == b || line.substr(a + 1, b - a - 1).find(' ') != std::string_view::npos) {
    return Refuse(400, "invalid_request", "malformed HTTP request line (expected METHOD TARGET HTTP/1.1)");
  }
  *method = std::string(line.substr(0, a));
  if (!IsToken(*method)) return Refuse(400, "invalid_request", "malformed HTTP method in the request line");
  if (std::find_if(std::begin(kMethods), std::end(kMethods), [&](const char* m) { return *method == m; }) ==
      std::end(kMethods)) {
    return Refuse(501, "not_implemented",
                  "method " + method->substr(0, 32) + " is not implemented (GET, HEAD, POST, PUT, PATCH, DELETE, OPTIONS)");
  }
  const std::string_view version = line.substr(b + 1);
  if (version != "HTTP/1.1" && version != "HTTP/1.0") {
    return Refuse(505, "http_version_not_supported", "HTTP version must be HTTP/1.1 or HTTP/1.0");
  }
  return std::nullopt;
}

std::optional<WireError> ParseContentLength(std::string_view value, size_t max_body, std::optional<size_t>* out) {
  if (value.empty() || value.size() > 19 || value.find_first_not_of("0123456789") != std::string_view::npos) {
    return Refuse(400, "invalid_request", "Content-Length must be a non-negative whole number of bytes");
  }
  const size_t length = std::stoull(std::string(value));
  if (out->has_value() && **out != length) return Refuse(400, "invalid_request", "two different Content-Length headers");
  if (length > max_body) {
    return Refuse(413, "body_too_large",
                  "the request body is " + std::to_string(length) + " bytes; the limit is " + std::to_string(max_body));
  }
  *out = length;
  return std::nullopt;
}

}  // namespace

const char* StatusReason(int status) {
  switch (status) {
    case 200: return "OK";
    case 400: return "Bad Request";
    case 401: return "Unauthorized";
    case 404: return "Not Found";
    case 408: return "Request Timeout";
    case 409: return "Conflict";
    case 410: return "Gone";
    case 411: return "Length Required";
    case 413: return "Payload Too Large";
    case 414: return "URI Too Long";
    case 417: return "Expectation Failed";
    case 429: return "Too Many Requests";
    case 431: return "Request Header Fields Too Large";
    case 500: return "Internal Server Error";
    case 501: return "Not Implemented";
    case 503: return "Service Unavailable";
    case 505: return "HTTP Version Not Supported";
    default: return "Error";
  }
}

Connection::Connection(int fd, const WireLimits& limits, const std::atomic<bool>* stopping, ByteBudget* budget)
    : fd_(fd), limits_(limits), stopping_(stopping), budget_(budget) {}

Connection::Deadline Connection::Bounded(Deadline deadline) {
  if (*stopping_ && !stop_deadline_) stop_deadline_ = Clock::now() + limits_.stop_grace;
  return stop_deadline_ ? std::min(deadline, *stop_deadline_) : deadline;
}

Connection::Fill Connection::Receive(Deadline deadline) {
  while (true) {
    const Deadline bounded = Bounded(deadline);
    const auto now = Clock::now();
    if (now >= bounded) return bounded < deadline ? Fill::kStopped : Fill::kTimeout;
    pollfd p{fd_, POLLIN, 0};
    const auto wait = std::min(std::chrono::duration_cast<std::chrono::milliseconds>(bounded - now), kPollSlice);
    const int ready = ::poll(&p, 1, static_cast<int>(wait.count()) + 1);
    if (ready < 0 && errno != EINTR) return Fill::kEof;
    if (ready <= 0) continue;
    // Into a buffer of its own, appended as received: growing pending_ by a
    // whole chunk first zeroed 64 KiB per read (server/README.md, "Where an
    // HTTP request's time goes").
    char chunk[kReceiveChunk];
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, MSG_DONTWAIT);
    if (n > 0) {
      pending_.append(chunk, static_cast<size_t>(n));
      return Fill::kMore;
    }
    if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) return Fill::kEof;
  }
}

std::optional<WireError> Connection::FillError(Fill fill, const char* what) const {
  switch (fill) {
    case Fill::kTimeout:
      return Refuse(408, "request_timeout",
                    std::string("the request's ") + what + " did not arrive within " +
                        std::to_string(limits_.request_timeout.count() / 1000.0).substr(0, 5) + " s of its first byte");
    case Fill::kStopped: return Refuse(503, "shutting_down", "the server is shutting down");
    case Fill::kEof: return Refuse(400, "invalid_request", std::string("the connection ended within the request's ") + what);
    case Fill::kMore: break;
  }
  return std::nullopt;
}

std::optional<WireError> Connection::ReadHead(Deadline deadline, size_t* head_end) {
  while ((*head_end = HeadEnd(pending_)) == std::string::npos) {
    const size_t line_end = pending_.find('\n');
    if (line_end > limits_.max_line_bytes && pending_.size() > limits_.max_line_bytes) {
      return Refuse(414, "uri_too_long",
                    "the request line is longer than " + std::to_string(limits_.max_line_bytes) + " bytes");
    }
    if (pending_.size() > limits_.max_head_bytes) {
      return Refuse(431, "headers_too_large",
                    "the request head is longer than " + std::to_string(limits_.max_head_bytes) + " bytes");
    }
    if (std::optional<WireError> e = FillError(Receive(deadline), "head")) return e;
  }
  if (pending_.find('\n') > limits_.max_line_bytes) {
    return Refuse(414, "uri_too_long", "the request line is longer than " + std::to_string(limits_.max_line_bytes) + " bytes");
  }
  if (*head_end > limits_.max_head_bytes) {
    return Refuse(431, "headers_too_large",
                  "the request head is longer than " + std::to_string(limits_.max_head_bytes) + " bytes");
  }
  return std::nullopt;
}

std::optional<WireError> Connection::ParseHead(size_t head_end, WireRequest* request,
                                               std::optional<size_t>* content_length, bool* chunked,
                                               bool* expect_continue) {
  const std::vector<std::string_view> lines = Lines(std::string_view(pending_).substr(0, head_end));
  std::string method;
  if (std::optional<WireError> e = ParseRequestLine(lines[0], &method)) return e;
  if (static_cast<int>(lines.size()) - 1 > limits_.max_headers) {
    return Refuse(431, "headers_too_large",
                  "the request has " + std::to_string(lines.size() - 1) + " header lines; the limit is " +
                      std::to_string(limits_.max_headers));
  }
  request->head.append(lines[0]).append("\r\n");
  bool has_transfer_encoding = false;
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::string_view line = lines[i];
    const size_t colon = line.find(':');
    const std::string_view name = line.substr(0, colon);
    if (colon == std::string_view::npos || !IsToken(name)) {
      return Refuse(400, "invalid_request", "malformed header line " + std::to_string(i) + " (expected Name: value)");
    }
    const std::string_view value = Trim(line.substr(colon + 1));
    if (EqualsIgnoringCase(name, "Content-Length")) {
      if (std::optional<WireError> e = ParseContentLength(value, limits_.max_body_bytes, content_length)) return e;
    } else if (EqualsIgnoringCase(name, "Transfer-Encoding")) {
      if (!EqualsIgnoringCase(value, "chunked")) {
        return Refuse(501, "not_implemented", "Transfer-Encoding must be chunked (the only one supported)");
      }
      has_transfer_encoding = *chunked = true;
    } else if (EqualsIgnoringCase(name, "Expect")) {
      if (!EqualsIgnoringCase(value, "100-continue")) {
        return Refuse(417, "expectation_failed", "the only Expect supported is 100-continue");
      }
      *expect_continue = true;
    } else {
      request->head.append(line).append("\r\n");
    }
  }
  if (has_transfer_encoding && content_length->has_value()) {
    return Refuse(400, "invalid_request", "both Content-Length and Transfer-Encoding given");
  }
  const bool needs_length = method == "POST" || method == "PUT" || method == "PATCH";
  if (needs_length && !*chunked && !content_length->has_value()) {
    return Refuse(411, "length_required", method + " needs a Content-Length header or Transfer-Encoding: chunked");
  }
  return std::nullopt;
}

std::optional<WireError> Connection::ReadBody(Deadline deadline, size_t length, WireRequest* request) {
  std::string& body = request->body;
  const size_t from_pending = std::min(length, pending_.size());
  body.reserve(length);
  body.assign(pending_, 0, from_pending);
  pending_.erase(0, from_pending);
  body.resize(length);
  size_t got = from_pending;
  while (got < length) {
    const Deadline bounded = Bounded(deadline);
    const auto now = Clock::now();
    if (now >= bounded) return FillError(bounded < deadline ? Fill::kStopped : Fill::kTimeout, "body");
    pollfd p{fd_, POLLIN, 0};
    const auto wait = std::min(std::chrono::duration_cast<std::chrono::milliseconds>(bounded - now), kPollSlice);
    const int ready = ::poll(&p, 1, static_cast<int>(wait.count()) + 1);
    if (ready < 0 && errno != EINTR) return FillError(Fill::kEof, "body");
    if (ready <= 0) continue;
    const ssize_t n = ::recv(fd_, body.data() + got, length - got, MSG_DONTWAIT);
    if (n > 0) got += n;
    else if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) return FillError(Fill::kEof, "body");
  }
  return std::nullopt;
}

std::optional<WireError> Connection::ReadLine(Deadline deadline, size_t max_bytes, std::string* line) {
  size_t nl;
  while ((nl = pending_.find('\n')) == std::string::npos || nl > max_bytes) {
    if (pending_.size() > max_bytes) {
      return Refuse(400, "invalid_request", "a chunk-size line is longer than " + std::to_string(max_bytes) + " bytes");
    }
    if (std::optional<WireError> e = FillError(Receive(deadline), "chunked body")) return e;
  }
  line->assign(pending_, 0, nl > 0 && pending_[nl - 1] == '\r' ? nl - 1 : nl);
  pending_.erase(0, nl + 1);
  return std::nullopt;
}

std::optional<WireError> Connection::ReadChunked(Deadline deadline, WireRequest* request) {
  std::string line;
  while (true) {
    if (std::optional<WireError> e = ReadLine(deadline, kMaxChunkLine, &line)) return e;
    const std::string_view digits = Trim(std::string_view(line).substr(0, line.find(';')));
    if (digits.empty() || digits.size() > 15 || digits.find_first_not_of("0123456789abcdefABCDEF") != std::string_view::npos) {
      return Refuse(400, "invalid_request", "malformed chunk size in the chunked body");
    }
    const size_t size = std::stoull(std::string(digits), nullptr, 16);
    if (size == 0) break;
    if (size > limits_.max_body_bytes - request->body.size()) {
      return Refuse(413, "body_too_large",
                    "the chunked request body is longer than the limit of " + std::to_string(limits_.max_body_bytes) +
                        " bytes");
    }
    if (!request->reservation.Grow(size, kBudgetWait)) {
      return WireError{503, "server_busy", "the server holds as many request bytes as it may; retry later", 1};
    }
    for (size_t left = size; left > 0;) {
      if (pending_.empty()) {
        if (std::optional<WireError> e = FillError(Receive(deadline), "chunked body")) return e;
      }
      const size_t take = std::min(left, pending_.size());
      request->body.append(pending_, 0, take);
      pending_.erase(0, take);
      left -= take;
    }
    while (pending_.size() < 2) {
      if (std::optional<WireError> e = FillError(Receive(deadline), "chunked body")) return e;
    }
    if (pending_.compare(0, 2, "\r\n") != 0) {
      return Refuse(400, "invalid_request", "a chunk is longer than its size line says");
    }
    pending_.erase(0, 2);
  }
  // Trailer lines, ignored, bounded as the head is.
  for (int lines = 0;; ++lines) {
    if (lines > limits_.max_headers) return Refuse(431, "headers_too_large", "too many trailer lines after the chunked body");
    if (std::optional<WireError> e = ReadLine(deadline, limits_.max_line_bytes, &line)) return e;
    if (line.empty()) return std::nullopt;
  }
}

Connection::Read Connection::Next(WireRequest* request, WireError* error) {
  *request = WireRequest{};
  request->reservation = budget_->Open();
  // Blank lines before a request are allowed (RFC 9112 2.2).
  const auto skip_blank = [this] { pending_.erase(0, std::min(pending_.find_first_not_of("\r\n"), pending_.size())); };
  skip_blank();
  if (pending_.empty()) {
    if (*stopping_) return Read::kEnded;
    // Waiting for a request that has not begun ends as soon as the server stops.
    const auto wait = first_request_done_ ? limits_.idle_timeout : limits_.request_timeout;
    for (const Deadline idle = Clock::now() + wait; pending_.empty(); skip_blank()) {
      const Deadline slice = std::min(idle, Clock::now() + kPollSlice);
      if (*stopping_ || Clock::now() >= idle) return Read::kEnded;
      const Fill fill = Receive(slice);
      if (fill == Fill::kEof) return Read::kEnded;
    }
  }
  const Deadline deadline = Clock::now() + limits_.request_timeout;
  auto refuse = [&](WireError e) {
    *error = std::move(e);
    return Read::kRefused;
  };
  size_t head_end = 0;
  if (std::optional<WireError> e = ReadHead(deadline, &head_end)) return refuse(*e);
  std::optional<size_t> content_length;
  bool chunked = false, expect_continue = false;
  if (std::optional<WireError> e = ParseHead(head_end, request, &content_length, &chunked, &expect_continue)) {
    return refuse(*e);
  }
  pending_.erase(0, head_end);
  in_body_ = true;
  const size_t length = content_length.value_or(0);
  if (!request->reservation.Grow(length, kBudgetWait)) {
    return refuse(WireError{503, "server_busy", "the server holds as many request bytes as it may; retry later", 1});
  }
  if (expect_continue && pending_.empty()) {
    constexpr std::string_view kContinue = "HTTP/1.1 100 Continue\r\n\r\n";
    if (!Write(kContinue.data(), kContinue.size())) return Read::kEnded;
  }
  std::optional<WireError> e = chunked ? ReadChunked(deadline, request) : ReadBody(deadline, length, request);
  if (e) return refuse(*e);
  request->head.append("Content-Length: ").append(std::to_string(request->body.size())).append("\r\n\r\n");
  first_request_done_ = true;
  in_body_ = false;
  return Read::kRequest;
}

bool Connection::Write(const char* data, size_t size) {
  Deadline deadline = Clock::now() + limits_.write_timeout;
  while (size > 0) {
    const Deadline bounded = Bounded(deadline);
    const auto now = Clock::now();
    if (now >= bounded) return false;
    const ssize_t n = ::send(fd_, data, size, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      data += n;
      size -= n;
      deadline = Clock::now() + limits_.write_timeout;  // a silent gap, not a total
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) return false;
    pollfd p{fd_, POLLOUT, 0};
    const auto wait = std::min(std::chrono::duration_cast<std::chrono::milliseconds>(bounded - now), kPollSlice);
    if (::poll(&p, 1, static_cast<int>(wait.count()) + 1) < 0 && errno != EINTR) return false;
  }
  return true;
}

void Connection::WriteError(const WireError& error, const std::string& json_body) {
  std::string response = "HTTP/1.1 " + std::to_string(error.status) + " " + StatusReason(error.status) + "\r\n";
  response += "Content-Type: application/json\r\nContent-Length: " + std::to_string(json_body.size()) + "\r\n";
  if (error.retry_after_s > 0) response += "Retry-After: " + std::to_string(error.retry_after_s) + "\r\n";
  response += "Connection: close\r\n\r\n" + json_body;
  Write(response.data(), response.size());
  // Let the reply reach the client before the close discards unread input
  // (a close with unread bytes sends a reset, which may destroy the reply,
  // and a client still sending its body reads the reply only after that):
  // what the client still sends is read and dropped while it keeps coming
  // (pausing at most a second when it is sending a body, else 100 ms), up
  // to a body's size limit and the request deadline.
  ::shutdown(fd_, SHUT_WR);
  char sink[65536];
  const Deadline linger = Bounded(Clock::now() + limits_.request_timeout);
  const int pause_ms = in_body_ && error.status != 408 ? 1000 : 100;
  size_t drained = 0;
  for (pollfd p{fd_, POLLIN, 0};
       Clock::now() < linger && drained <= limits_.max_body_bytes && ::poll(&p, 1, pause_ms) > 0;) {
    if (p.revents & (POLLERR | POLLHUP)) break;
    const ssize_t n = ::recv(fd_, sink, sizeof sink, MSG_DONTWAIT);
    if (n <= 0) break;
    drained += n;
  }
}

}  // namespace mocapnet::server
