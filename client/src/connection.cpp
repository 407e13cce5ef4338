#include "mocapnet/client/connection.h"

#include <thread>

#include "http_connection.h"
#include "mocapnet/proto/operations.h"
#include "zmq_connection.h"

namespace mocapnet::client {

namespace {

Status ReplyStatus(const Reply& r, const std::string& what, const std::string& url) {
  std::string line = what + ": " + url + " answered " + std::to_string(r.status) + " " + r.error_code();
  if (!r.error_message().empty()) line += ": " + r.error_message();
  if (r.status == 503) return Status::Unavailable(line);
  if (r.status == 404 || r.status == 410) return Status::NotFound(line);
  if (r.status >= 400 && r.status < 500) return Status::InvalidArgument(line);
  return Status::Internal(line);
}

bool IsDuplicateAppend(const Request& request, const Exchange& e) {
  return request.numbered && e.delivered() && e.reply.status == 409 && e.reply.error_code() == "already_appended";
}

}  // namespace

Result<Endpoint> ParseEndpoint(const std::string& url) {
  Endpoint e;
  e.url = url;
  std::string rest;
  if (url.starts_with("http://")) {
    e.protocol = Protocol::kHttp;
    rest = url.substr(7);
  } else if (url.starts_with("tcp://")) {
    e.protocol = Protocol::kZmq;
    rest = url.substr(6);
  } else {
    return Status::InvalidArgument("server '" + url + "': expected http://HOST:PORT (HTTP) or tcp://HOST:PORT (ZeroMQ)");
  }
  if (!rest.empty() && rest.back() == '/') rest.pop_back();
  const size_t colon = rest.rfind(':');
  if (colon == std::string::npos || colon == 0) return Status::InvalidArgument("server '" + url + "': no HOST:PORT");
  e.host = rest.substr(0, colon);
  const std::string port = rest.substr(colon + 1);
  char* end = nullptr;
  const long p = std::strtol(port.c_str(), &end, 10);
  if (port.empty() || *end != '\0' || p < 1 || p > 65535) {
    return Status::InvalidArgument("server '" + url + "': port must be 1..65535");
  }
  e.port = static_cast<int>(p);
  return e;
}

const char* ProtocolName(Protocol protocol) { return protocol == Protocol::kHttp ? "http" : "zmq"; }

Request MakeRequest(std::string op, const nlohmann::json& body, std::string session) {
  Request r;
  r.op = std::move(op);
  r.session = std::move(session);
  r.body = body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  const proto::Operation* row = proto::FindOperation(r.op);
  r.numbered = row && row->retry == proto::Retry::kWhenNumbered && body.contains("first_frame");
  return r;
}

std::string Reply::error_code() const {
  const auto e = body.find("error");
  if (e != body.end() && e->is_object() && e->contains("code") && (*e)["code"].is_string()) {
    return (*e)["code"].get<std::string>();
  }
  return ok() ? "" : "http_" + std::to_string(status);
}

std::string Reply::error_message() const {
  const auto e = body.find("error");
  if (e != body.end() && e->is_object() && e->contains("message") && (*e)["message"].is_string()) {
    return (*e)["message"].get<std::string>();
  }
  return "";
}

const char* TransportErrorName(TransportError error) {
  switch (error) {
    case TransportError::kNone: return "ok";
    case TransportError::kCannotConnect: return "cannot_connect";
    case TransportError::kTimedOut: return "timeout";
    case TransportError::kConnectionLost: return "connection_lost";
  }
  return "unknown";
}

Status Exchange::ToStatus(const std::string& what) const {
  if (!delivered()) {
    return Status::Unavailable(what + ": " + error_text + (attempts > 1 ? " (" + std::to_string(attempts) + " attempts)" : ""));
  }
  if (reply.ok()) return Status::Ok();
  return ReplyStatus(reply, what, server);
}

std::string Exchange::Kind() const {
  if (!delivered()) return TransportErrorName(error);
  if (reply.ok()) return "ok";
  return std::to_string(reply.status) + " " + reply.error_code();
}

bool MayRetry(const Request& request, const Exchange& e) {
  if (e.delivered()) return e.reply.status == 503;  // refused before any work
  if (e.error == TransportError::kCannotConnect) return true;  // never reached the server (ZeroMQ: see Call)
  // Maybe applied: only what is harmless to repeat.
  const proto::Operation* row = proto::FindOperation(request.op);
  return !row  // an unknown op is applied nowhere
         || row->retry == proto::Retry::kYes || (row->retry == proto::Retry::kWhenNumbered && request.numbered);
}

Result<std::unique_ptr<Connection>> Connection::Open(const Endpoint& endpoint, const ClientOptions& options) {
  if (options.connect_timeout.count() < 1 || options.timeout.count() < 1 || options.retries < 0) {
    return Status::InvalidArgument("timeouts must be at least 1 ms and retries at least 0");
  }
  if (endpoint.protocol == Protocol::kHttp) return std::unique_ptr<Connection>(new HttpConnection(endpoint, options));
  return std::unique_ptr<Connection>(new ZmqConnection(endpoint, options));
}

Exchange Connection::Call(const Request& request) {
  for (int attempt = 0;; ++attempt) {
    Exchange e = Attempt(request);
    e.attempts = attempt + 1;
    e.server = endpoint_.url;
    if (attempt > 0 && IsDuplicateAppend(request, e)) {
      e.retried_duplicate = true;
      return e;
    }
    if (attempt >= options_.retries || !MayRetry(request, e)) return e;
    // libzmq kept reconnecting for the whole connect timeout: a retry would only wait longer.
    if (e.error == TransportError::kCannotConnect && endpoint_.protocol == Protocol::kZmq) return e;
    std::this_thread::sleep_for(options_.retry_backoff * (1 << std::min(attempt, 10)));
  }
}

Result<Reply> Connection::CallOk(const Request& request, const std::string& what) {
  Exchange e = Call(request);
  if (Status s = e.ToStatus(what); !s.ok()) return s;
  return std::move(e.reply);
}

}  // namespace mocapnet::client
