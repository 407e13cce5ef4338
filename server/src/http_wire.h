// HttpWire: reads HTTP/1.1 requests off a client socket with bounds, ahead
// of cpp-httplib.
//
// cpp-httplib 0.11.4 (Debian's, compiled) reads requests itself with no
// bound on the number of headers, none on chunked bodies or bodies without
// a length, a timeout per read instead of per request, and it loses
// pipelined requests. So the HTTP front reads each request here first,
// whole and within limits, and hands cpp-httplib a normalized copy (one
// Content-Length, no Transfer-Encoding, no Expect) to route and answer:
//   * request line at most max_line_bytes (414 uri_too_long), head at most
//     max_head_bytes and max_headers lines (431 headers_too_large);
//   * methods GET HEAD POST PUT PATCH DELETE OPTIONS, else 501
//     not_implemented; HTTP/1.0 or HTTP/1.1, else 505;
//   * Content-Length: digits only (400 otherwise, "-1" included), at most
//     max_body_bytes (413, before any "100 Continue"); chunked bodies are
//     decoded as they arrive and refused at the same size; a POST, PUT or
//     PATCH with neither gets 411 length_required;
//   * the head and body of one request must arrive within request_timeout
//     of its first byte (408 request_timeout), and a kept-alive connection
//     waits idle_timeout for the next request's first byte;
//   * every body byte is reserved in the server's ByteBudget first (503
//     server_busy when it stays spent for a second);
//   * bytes after a request are the next request (pipelining).
// Every refusal closes the connection, since what follows cannot be framed;
// before closing, what the client still sends (a body it is writing) is read
// and dropped, up to max_body_bytes, so that it can read the refusal.
// Writes wait at most write_timeout for the client to take more bytes.
// When `stopping` turns true, a connection between requests ends at once
// and every wait ends within stop_grace.
//
// Thread safety: one Connection per thread; `stopping` and the budget are shared.
#pragma once

#include <atomic>
#include <chrono>
#include <optional>
#include <string>

#include "budget.h"

namespace mocapnet::server {

struct WireLimits {
  size_t max_line_bytes = 8192;
  size_t max_head_bytes = 16384;
  int max_headers = 100;
  size_t max_body_bytes = 8 << 20;
  std::chrono::milliseconds request_timeout{10000};
  std::chrono::milliseconds idle_timeout{2000};
  std::chrono::milliseconds write_timeout{10000};
  std::chrono::milliseconds stop_grace{2000};
};

// Why a request was refused before cpp-httplib saw it.
struct WireError {
  int status = 400;
  std::string code;     // the JSON error code (service.h)
  std::string message;  // names what was wrong and where
  int retry_after_s = 0;  // > 0: Retry-After (503 server_busy)
};

struct WireRequest {
  std::string head;  // normalized request line and headers, ending in Content-Length and a blank line
  std::string body;
  ByteBudget::Reservation reservation;  // holds body's bytes in the budget until the reply is sent
};

// The reason phrase of an HTTP status ("Payload Too Large").
const char* StatusReason(int status);

class Connection {
 public:
  Connection(int fd, const WireLimits& limits, const std::atomic<bool>* stopping, ByteBudget* budget);

  enum class Read {
    kRequest,  // *request holds the next request
    kEnded,    // the client closed, went idle or the server stops, between requests
    kRefused,  // *error says why; answer it and close
  };
  Read Next(WireRequest* request, WireError* error);

  // Writes all of [data, data + size); false if the client stopped taking
  // bytes for write_timeout, went away, or the stop grace ran out.
  bool Write(const char* data, size_t size);
  // A complete response with a JSON body and "Connection: close".
  void WriteError(const WireError& error, const std::string& json_body);

  // Whether any byte of a request was read since the last complete one.
  bool mid_request() const { return !pending_.empty(); }
  int fd() const { return fd_; }

 private:
  using Deadline = std::chrono::steady_clock::time_point;
  enum class Fill { kMore, kEof, kTimeout, kStopped };
  // Appends what the socket has to pending_, waiting until `deadline`.
  Fill Receive(Deadline deadline);
  // The deadline, earlier when the server is stopping.
  Deadline Bounded(Deadline deadline);
  std::optional<WireError> ReadHead(Deadline deadline, size_t* head_end);
  std::optional<WireError> ParseHead(size_t head_end, WireRequest* request, std::optional<size_t>* content_length,
                                     bool* chunked, bool* expect_continue);
  std::optional<WireError> ReadBody(Deadline deadline, size_t length, WireRequest* request);
  std::optional<WireError> ReadChunked(Deadline deadline, WireRequest* request);
  // One line of the chunked framing, without its CRLF; consumed from pending_.
  std::optional<WireError> ReadLine(Deadline deadline, size_t max_bytes, std::string* line);
  std::optional<WireError> FillError(Fill fill, const char* what) const;

  const int fd_;
  const WireLimits limits_;
  const std::atomic<bool>* const stopping_;
  ByteBudget* const budget_;
  std::string pending_;  // bytes read but not yet part of a request
  std::optional<Deadline> stop_deadline_;
  bool first_request_done_ = false;  // later requests wait idle_timeout to begin
  bool in_body_ = false;             // a request's head was read, its body not yet
};

}  // namespace mocapnet::server
