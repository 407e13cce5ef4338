// Connection: one client connection to a mocapnet-server, over HTTP/JSON
// or ZeroMQ, with the same operations and replies on both.
//
// A Request names an operation by its ZeroMQ name ("estimate",
// "session.open", "session.append", ...: the rows of proto::kOperations,
// proto/include/mocapnet/proto/operations.h) and carries the JSON body the
// HTTP route takes; over HTTP it goes to that operation's route
// (POST /v1/estimate, POST /v1/sessions/{id}/frames, ...) on one keep-alive
// connection, over ZeroMQ as one message {"op", "id", "session", ...body}
// on one DEALER socket.
//
// Timeouts and retries (ClientOptions): a connection attempt waits at most
// connect_timeout, a reply at most timeout. A request is retried, up to
// `retries` times with a backoff doubling from retry_backoff, when
//   * it surely was not applied: no connection could be made, or the server
//     answered 503 (busy, too many sessions, shutting down); or
//   * it may have been applied (timeout, connection lost mid-request) and
//     repeating it is harmless: the operation's proto::Retry, i.e. every
//     operation but session.open and un-numbered session.append. A numbered
//     append ("first_frame") that was
//     applied before the retry gets 409 already_appended and is never
//     applied twice; Exchange::retried_duplicate says so.
// Any other error reply is returned at once. Over ZeroMQ a server that is
// not listening cannot be told apart from a slow one: it shows as "cannot
// connect" after connect_timeout (the socket queues only to live peers),
// and that is not retried, since libzmq itself reconnected all along.
//
// Thread safety: a Connection is used by one thread at a time; open one per
// thread (Pipeline does). Nothing here throws: library exceptions are
// caught and become Exchange errors.
#pragma once

#include <chrono>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "mocapnet/status.h"

namespace mocapnet::client {

enum class Protocol { kHttp, kZmq };

struct Endpoint {
  Protocol protocol = Protocol::kHttp;
  std::string host;
  int port = 0;
  std::string url;  // "http://HOST:PORT" or "tcp://HOST:PORT"
};

// "http://HOST:PORT" (HTTP) or "tcp://HOST:PORT" (ZeroMQ); the port is required.
Result<Endpoint> ParseEndpoint(const std::string& url);
const char* ProtocolName(Protocol protocol);  // "http", "zmq"

struct ClientOptions {
  // HTTP: longer than the kernel's first SYN retransmission (1 s), for a
  // listen queue that overflowed; ZeroMQ: how long a dead server takes to show.
  std::chrono::milliseconds connect_timeout{3000};
  std::chrono::milliseconds timeout{10000};  // for each reply
  int retries = 2;                           // extra attempts, as documented above
  std::chrono::milliseconds retry_backoff{100};
};

struct Request {
  std::string op;
  std::string session;       // for session.append, session.bvh, session.close
  std::string body = "{}";   // a serialized JSON object
  bool numbered = false;     // a session.append carrying "first_frame"
};

// Builds a Request from a JSON object body.
Request MakeRequest(std::string op, const nlohmann::json& body = nlohmann::json::object(), std::string session = "");

struct Reply {
  int status = 0;                 // the HTTP status (ZeroMQ: the reply's "status")
  nlohmann::json body;            // the JSON reply; {} for a text reply over HTTP
  std::string text;               // session.bvh: the BVH; metrics: the text
  bool ok() const { return status >= 200 && status < 300; }
  std::string error_code() const;     // body.error.code, or "" (or "http_<status>" without one)
  std::string error_message() const;  // body.error.message, or ""
};

enum class TransportError { kNone, kCannotConnect, kTimedOut, kConnectionLost };
const char* TransportErrorName(TransportError error);  // "cannot_connect", "timeout", "connection_lost"

// What became of one request, after its retries.
struct Exchange {
  TransportError error = TransportError::kNone;
  std::string error_text;          // when error != kNone: what failed, naming the server
  Reply reply;                     // when error == kNone
  std::string server;              // the endpoint's URL
  int attempts = 0;
  bool retried_duplicate = false;  // a retried numbered append found already applied (409)

  bool delivered() const { return error == TransportError::kNone; }
  // OK for a 2xx reply; else one line naming `what`, the server and the failure.
  Status ToStatus(const std::string& what) const;
  // "ok", a TransportErrorName, or "<status> <error code>" (e.g. "409 out_of_order").
  std::string Kind() const;
};

class Connection {
 public:
  // Never fails on an unreachable server (the first request tells);
  // errors are invalid options only.
  static Result<std::unique_ptr<Connection>> Open(const Endpoint& endpoint, const ClientOptions& options);
  virtual ~Connection() = default;

  // Sends the request and waits for its reply, retrying as documented above.
  Exchange Call(const Request& request);
  // The typed form: the reply of a 2xx answer, else the Status of the failure.
  Result<Reply> CallOk(const Request& request, const std::string& what);

  const Endpoint& endpoint() const { return endpoint_; }
  const ClientOptions& options() const { return options_; }

 protected:
  Connection(Endpoint endpoint, ClientOptions options) : endpoint_(std::move(endpoint)), options_(options) {}
  // One attempt, no retry.
  virtual Exchange Attempt(const Request& request) = 0;

 private:
  Endpoint endpoint_;
  ClientOptions options_;
};

// Whether `exchange`, the outcome of an attempt at `request`, may be retried.
bool MayRetry(const Request& request, const Exchange& exchange);

}  // namespace mocapnet::client
