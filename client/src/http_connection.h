// HttpConnection: a Connection over one keep-alive HTTP/1.1 connection
// (cpp-httplib). Each operation goes to its route of the server's API.
#pragma once

#include <memory>

#include "mocapnet/client/connection.h"

namespace httplib {
class Client;
}

namespace mocapnet::client {

class HttpConnection : public Connection {
 public:
  HttpConnection(const Endpoint& endpoint, const ClientOptions& options);
  ~HttpConnection() override;

 protected:
  Exchange Attempt(const Request& request) override;

 private:
  std::unique_ptr<httplib::Client> http_;
};

}  // namespace mocapnet::client
