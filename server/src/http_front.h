// HttpFront: the HTTP/JSON face of the Service (cpp-httplib).
//
// Routes (proto/openapi.yaml): GET /healthz, /readyz, /metrics, /v1/models,
// /v1/skeleton; POST /v1/estimate, /v1/sessions,
// /v1/sessions/{id}/frames; GET and DELETE /v1/sessions/{id}/bvh and
// /v1/sessions/{id}. Every error, the library's own included (unknown route,
// body too large, malformed request line), gets the Service's JSON error body.
//
// Thread safety: Bind(), then Run() on one thread; Stop() from any other
// thread makes Run() return after the requests in flight are answered.
#pragma once

#include <string>

#include "log.h"
#include "metrics.h"
#include "service.h"

// After every header that uses Eigen: httplib.h includes <resolv.h>, whose
// `_res` macro breaks Eigen's declarations that name a parameter `_res`.
#include <httplib.h>

namespace mocapnet::server {

// cpp-httplib listens with a backlog of 5 (compiled into Debian's library),
// so a burst of connections loses SYNs and each lost one waits a second for
// the kernel's retry. Listening again on the bound socket raises it.
class ListeningServer : public httplib::Server {
 public:
  bool RaiseBacklog(int backlog);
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
  void Route(const char* method, const std::string& pattern, const std::string& route, Operation op);
  void Send(const Reply& reply, httplib::Response& res) const;
  // Who the request is from, for per-client limits without API keys.
  std::string ClientAddress(const httplib::Request& req) const;

  Service* const service_;
  Metrics* const metrics_;
  Logger* const log_;
  ListeningServer http_;
  int port_ = 0;
};

}  // namespace mocapnet::server
