// ZmqConnection: a Connection over one DEALER socket (proto/zmq.md).
//
// The socket queues messages only to a completed connection (ZMQ_IMMEDIATE),
// so a send that finds no server within connect_timeout fails as "cannot
// connect" and was never delivered. A monitor on the socket notices a
// dropped connection while a reply is awaited (connection lost, at once
// rather than at the timeout). Replies are matched by the "id" each request
// carries; a late reply to an earlier, timed-out request is discarded.
#pragma once

#include <cstdint>
#include <memory>
#include <zmq.hpp>

#include "mocapnet/client/connection.h"

namespace mocapnet::client {

class ZmqConnection : public Connection {
 public:
  ZmqConnection(const Endpoint& endpoint, const ClientOptions& options);

 protected:
  Exchange Attempt(const Request& request) override;

 private:
  std::string Message(const Request& request, std::uint64_t id) const;
  // Waits for the reply carrying `id` until `deadline`.
  Exchange AwaitReply(std::uint64_t id, std::chrono::steady_clock::time_point deadline, const std::string& where);
  bool Disconnected();  // drains the monitor; true if the connection dropped

  std::shared_ptr<zmq::context_t> context_;
  zmq::socket_t socket_, monitor_;
  std::uint64_t next_id_ = 1;
};

}  // namespace mocapnet::client
