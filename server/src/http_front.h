// HttpFront: the HTTP/JSON face of the Service (cpp-httplib).
//
// Routes: every row of proto::kOperations with an HTTP method
// (proto/include/mocapnet/proto/operations.h, documented in
// proto/openapi.yaml), among them GET /v1/sessions/{id}/events (Server-Sent
// Events) and GET /viewer and /viewer/{file} (viewer_files.h). Every error, the
// library's own included (unknown route, body too large, malformed request
// line), gets the Service's JSON error body.
//
// Event streams: each holds its HTTP thread while open (at most
// ServerOptions::max_event_streams at once, Service::OpenEvents); its
// writer waits for frames in slices of kEventWaitSlice, so it notices a
// stopping server, and sends a comment line after kEventKeepAlive without
// frames, so that proxies keep the connection and a client that went away
// is noticed. A client that stops reading loses frames (events.h), then is
// dropped when a write has waited WireLimits::write_timeout.
//
// Connections: requests are read by http_wire.h (bounds on the head, the
// body, the time a request takes to arrive, pipelining) before the library
// routes them; a client address may hold max_connections_per_client
// connections at once (503 too_many_connections beyond, unless
// trust_forwarded_for: then the proxy in front bounds them), so a few
// clients cannot hold every worker thread. Bodies of 1 MiB or more are
// followed by malloc_trim, so their memory goes back to the system.
//
// The hot route, POST /v1/estimate, is answered without the library (its
// second reading of the head, its routing and head writing; DirectRequest):
// the same reply, head and metrics as through it, byte for byte.
//
// Thread safety: Bind(), then Run() on one thread; Stop() from any other
// thread makes Run() return after the requests in flight are answered
// (within WireLimits::stop_grace for their replies); connections waiting
// for a request end at once.
#pragma once

#include <atomic>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>

#include "http_wire.h"
#include "log.h"
#include "mocapnet/proto/operations.h"
#include "metrics.h"
#include "mocapnet/thread_annotations.h"
#include "service.h"
#include "viewer_files.h"

// After every header that uses Eigen: httplib.h includes <resolv.h>, whose
// `_res` macro breaks Eigen's declarations that name a parameter `_res`.
#include <httplib.h>

namespace mocapnet::server {

// cpp-httplib's server with our connection handling: every accepted
// socket goes to `serve` (which reads requests with http_wire.h's bounds
// and hands each to Process), not to the library's own reading.
class ListeningServer : public httplib::Server {
 public:
  // cpp-httplib listens with a backlog of 5 (compiled into Debian's library),
  // so a burst of connections loses SYNs and each lost one waits a second for
  // the kernel's retry. Listening again on the bound socket raises it.
  bool RaiseBacklog(int backlog);
  // Routes and answers one complete request read from `stream`; false when
  // the connection must close (the reply said so, or it could not be written).
  bool Process(httplib::Stream& stream, bool close_connection);

  std::function<void(int fd)> serve;

 private:
  bool process_and_close_socket(socket_t sock) override;
};

// A request the front answers itself: POST of exactly `path` (no query)
// with none of the headers cpp-httplib acts on for such a request
// (Accept-Encoding and Content-Encoding: compression; Range; form and
// multipart bodies), which go through the library. The headers the answer
// needs, as the library reads them: names without case, values trimmed, the
// first of repeated ones.
struct DirectRequest {
  bool http10 = false;  // HTTP/1.0: the connection closes unless "Connection: Keep-Alive"
  std::string connection, authorization, forwarded_for;
  // `head` as http_wire.h normalizes it (CRLF lines, a blank last line); nullopt: not direct.
  static std::optional<DirectRequest> Of(std::string_view head, std::string_view path);
};

class HttpFront {
 public:
  HttpFront(Service* service, Metrics* metrics, Logger* log);

  // Binds HOST:PORT (port 0: a free one); the error names the address.
  Status Bind(const std::string& host_port);
  void Run();
  // Returns once Run() accepts connections (Stop() before that would be lost).
  void WaitUntilRunning() const;
  void Stop();
  int port() const { return port_; }

 private:
  // An operation on a request from `client` (AccessControl's name).
  using Operation = std::function<Reply(const httplib::Request&, const std::string& client)>;
  // Serves `row` (its method and path; its path is also the metrics' route) with `op`.
  void Route(const proto::Operation& row, Operation op);
  void Send(const Reply& reply, httplib::Response& res) const;
  // What every route does around its operation: admits the request (unless
  // `probe`: no key asked), then `op` with the client's name (Admit's).
  Reply Answer(bool probe, const std::string& authorization, const std::string& peer, const std::string& forwarded_for,
               const std::function<Reply(const std::string& client)>& op);
  // An answered request of `route` to the metrics (and the debug log).
  void Count(const std::string& route, const std::string& method, const Reply& reply,
             std::chrono::steady_clock::time_point start) const;
  // A request body as JSON (an empty body reads as {}), or the refusal.
  std::optional<Reply> BodyJson(std::string_view body, json* out) const;
  Reply Estimate(std::string_view body);
  // Answers a DirectRequest (the estimate route) and writes the reply as the
  // library would, with "Connection: close" when `last`; false when the
  // connection must close.
  bool AnswerDirect(const DirectRequest& request, std::string_view body, const std::string& address, bool last,
                    Connection* connection);
  // The 500 reply of an exception an operation threw (logged).
  Reply InternalError(std::exception_ptr ep) const;
  // An event stream's reply: the chunked text/event-stream body.
  void SendStream(std::shared_ptr<EventStream> stream, httplib::Response& res) const;
  // Who the request is from, for per-client limits without API keys.
  // `peer`, or with trust_forwarded_for the first address of `forwarded_for` (the header's value) when given.
  std::string ClientAddress(const std::string& peer, const std::string& forwarded_for) const;
  // Reads, answers and closes one connection (a worker thread of the pool).
  void ServeConnection(int fd);
  // Counts a connection of `address`; false when it has its limit open.
  bool OpenConnection(const std::string& address);
  void CloseConnection(const std::string& address);

  Service* const service_;
  Metrics* const metrics_;
  Logger* const log_;
  ListeningServer http_;
  int port_ = 0;
  WireLimits wire_;
  std::atomic<bool> stopping_{false};
  Mutex connections_mutex_;
  std::map<std::string, int> connections_ GUARDED_BY(connections_mutex_);  // open per client address
  ViewerFiles viewer_;
  std::string keep_alive_;                        // the Keep-Alive header's value
  const proto::Operation* estimate_row_ = nullptr;  // of proto::kOperations
};

// The requests one connection carries (its Keep-Alive header's max=): the
// last is answered with "Connection: close" and the connection closes, so
// a client's connection is renewed rather than held forever.
inline constexpr int kRequestsPerConnection = 1000;
inline constexpr std::chrono::milliseconds kEventWaitSlice{200};
inline constexpr std::chrono::seconds kEventKeepAlive{15};
// An event stream's socket send buffer (SO_SNDBUF; the kernel doubles it):
// about 50 frame events, beside the kEventQueueFrames of its queue.
inline constexpr int kEventSocketBufferBytes = 32 << 10;

}  // namespace mocapnet::server
