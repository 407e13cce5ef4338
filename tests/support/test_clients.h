// Test helpers: a loopback server with test options, and bounded HTTP and
// ZeroMQ (DEALER) clients that fail the test instead of hanging.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>
#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "log.h"
#include "mocapnet/server/server.h"
#include "testing.h"

// After every Eigen header (see http_front.h).
#include <httplib.h>

namespace mocapnet::server::testing {

using nlohmann::json;

inline ServerOptions TestOptions() {
  ServerOptions o;
  o.models_dir = MOCAPNET_SOURCE_DIR "/models";
  o.http = "127.0.0.1:0";
  o.zmq = "tcp://127.0.0.1:0";
  o.http_threads = 16;
  o.zmq_threads = 4;
  o.batching.workers = 2;
  o.log.level = "warn";
  return o;
}

inline std::unique_ptr<Server> StartServer(const ServerOptions& options) {
  Result<std::unique_ptr<Server>> server = Server::Start(options);
  EXPECT_TRUE(server.ok()) << server.status().message();
  return server.ok() ? std::move(*server) : nullptr;
}

struct HttpReply {
  int status = 0;
  json body;
  std::string text;
  std::string header(const char* name) const { return headers.count(name) ? headers.find(name)->second : ""; }
  httplib::Headers headers;
};

class Http {
 public:
  explicit Http(int port) : client_("127.0.0.1", port) {
    client_.set_connection_timeout(5);
    client_.set_read_timeout(20);
    client_.set_write_timeout(20);
  }
  HttpReply Get(const std::string& path) { return Wrap(client_.Get(path.c_str())); }
  HttpReply Delete(const std::string& path) { return Wrap(client_.Delete(path.c_str())); }
  HttpReply Post(const std::string& path, const json& body) { return PostText(path, body.dump()); }
  HttpReply PostText(const std::string& path, const std::string& body) {
    return Wrap(client_.Post(path.c_str(), body, "application/json"));
  }

 private:
  static HttpReply Wrap(const httplib::Result& r) {
    HttpReply out;
    if (!r) {
      ADD_FAILURE() << "HTTP request failed: " << httplib::to_string(r.error());
      return out;
    }
    out.status = r->status;
    out.text = r->body;
    out.headers = r->headers;
    if (r->get_header_value("Content-Type") == "application/json") out.body = json::parse(r->body);
    return out;
  }
  httplib::Client client_;
};

// A DEALER socket whose every receive is bounded in time.
class Dealer {
 public:
  explicit Dealer(const std::string& endpoint) : socket_(context_, zmq::socket_type::dealer) {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.set(zmq::sockopt::rcvtimeo, 20000);
    socket_.connect(endpoint);
  }
  void Send(const json& request) { socket_.send(zmq::buffer(request.dump()), zmq::send_flags::none); }
  void SendParts(const std::vector<std::string>& parts) {
    std::vector<zmq::const_buffer> buffers;
    for (const std::string& p : parts) buffers.push_back(zmq::buffer(p));
    zmq::send_multipart(socket_, buffers);
  }
  json Receive() {
    std::vector<zmq::message_t> parts;
    const auto got = zmq::recv_multipart(socket_, std::back_inserter(parts));
    if (!got || parts.empty()) {
      ADD_FAILURE() << "no ZeroMQ reply within the timeout";
      return json();
    }
    return json::parse(parts.back().to_string());
  }
  json Call(const json& request) {
    Send(request);
    return Receive();
  }

 private:
  zmq::context_t context_;
  zmq::socket_t socket_;
};

}  // namespace mocapnet::server::testing
