#include "http_connection.h"

#include <chrono>

#include "mocapnet/keypoint_json.h"
#include "mocapnet/proto/operations.h"

#include <httplib.h>  // after every header that pulls in Eigen (resolv.h's _res macro)

namespace mocapnet::client {

namespace {

struct Route {
  const char* method;
  std::string path;
};

// The HTTP route of an operation (proto::kOperations).
Result<Route> RouteOf(const Request& r) {
  const proto::Operation* op = proto::FindOperation(r.op);
  if (!op || !op->method) return Status::InvalidArgument("unknown operation '" + r.op + "'");
  return Route{op->method, proto::SessionPath(*op, r.session)};
}

void SetTimeout(httplib::Client& c, void (httplib::Client::*set)(time_t, time_t), std::chrono::milliseconds t) {
  (c.*set)(t.count() / 1000, (t.count() % 1000) * 1000);
}

Reply ReadReply(const httplib::Response& res) {
  Reply r;
  r.status = res.status;
  if (res.get_header_value("Content-Type").starts_with("application/json")) {
    // ParseJson: the fast path for small replies, and a bound on nesting.
    Result<nlohmann::json> body = ParseJson(res.body, "reply");
    r.body = body.ok() ? std::move(*body) : nlohmann::json::object();
  } else {
    r.body = nlohmann::json::object();
    r.text = res.body;
  }
  return r;
}

}  // namespace

HttpConnection::HttpConnection(const Endpoint& endpoint, const ClientOptions& options)
    : Connection(endpoint, options), http_(std::make_unique<httplib::Client>(endpoint.host, endpoint.port)) {
  SetTimeout(*http_, &httplib::Client::set_connection_timeout, options.connect_timeout);
  SetTimeout(*http_, &httplib::Client::set_read_timeout, options.timeout);
  SetTimeout(*http_, &httplib::Client::set_write_timeout, options.timeout);
  http_->set_keep_alive(true);
  http_->set_tcp_nodelay(true);
}

HttpConnection::~HttpConnection() = default;

Exchange HttpConnection::Attempt(const Request& request) {
  Exchange e;
  Result<Route> route = RouteOf(request);
  if (!route.ok()) {
    e.reply.status = 400;
    e.reply.body = {{"error", {{"code", "invalid_request"}, {"message", route.status().message()}}}};
    return e;
  }
  const auto start = std::chrono::steady_clock::now();
  try {
    const std::string m = route->method;
    httplib::Result res = m == "GET"    ? http_->Get(route->path.c_str())
                          : m == "POST" ? http_->Post(route->path.c_str(), request.body, "application/json")
                                        : http_->Delete(route->path.c_str());
    if (res) {
      e.reply = ReadReply(*res);
      return e;
    }
    const httplib::Error error = res.error();
    const std::string where = endpoint().url + " (" + request.op + ")";
    if (error == httplib::Error::Connection || error == httplib::Error::ConnectionTimeout) {
      e.error = TransportError::kCannotConnect;
      e.error_text = "cannot connect to " + endpoint().url +
                     (error == httplib::Error::Connection ? " (refused or unreachable)" : " (timed out)");
    } else if (std::chrono::steady_clock::now() - start >= options().timeout) {
      e.error = TransportError::kTimedOut;
      e.error_text = "no reply from " + where + " within " + std::to_string(options().timeout.count()) + " ms";
    } else {
      e.error = TransportError::kConnectionLost;
      e.error_text = "connection to " + where + " lost: " + httplib::to_string(error);
    }
  } catch (const std::exception& ex) {
    e.error = TransportError::kConnectionLost;
    e.error_text = endpoint().url + ": " + ex.what();
  }
  return e;
}

}  // namespace mocapnet::client
