// The service's operations, one row each: the only list of them. The HTTP
// front (server/src/http_front.cpp) routes the rows with an HTTP path, the
// ZeroMQ front (server/src/zmq_front.cpp) serves the rows with `zmq` set,
// and the client (client/src/http_connection.cpp, connection.cpp) sends
// each operation to its route and retries by its `retry`.
// server/src/proto_test.cpp checks the rows against the documents:
// openapi.yaml has every row's path and method and no other, zmq.md and
// zmq-request.schema.json every ZeroMQ op and no other.
//
// Thread safety: constant data and pure functions.
#pragma once

#include <string>
#include <string_view>

namespace mocapnet::proto {

// Whether a request that may have been applied (a timeout, a connection
// lost mid-request) can be sent again without changing what it did.
enum class Retry {
  kYes,           // repeating it is harmless
  kNo,            // it could be applied twice (a second session)
  kWhenNumbered,  // only when it carries "first_frame" (a duplicate then gets 409 already_appended)
};

struct Operation {
  const char* name;         // the ZeroMQ "op" when `zmq`; the metrics' name of an HTTP-only route otherwise
  const char* method;       // "GET", "POST", "DELETE"; nullptr: not served over HTTP
  const char* path;         // the route as openapi.yaml writes it; {id}: the session, {file}: a viewer file
  bool zmq;                 // served over ZeroMQ
  bool needs_session;       // takes a session id ({id}; over ZeroMQ the "session" field)
  bool needs_key;           // with API keys configured (probes of orchestrators do without)
  Retry retry;
};

inline constexpr Operation kOperations[] = {
    // name              method    path                         zmq    session key    retry
    {"health",           "GET",    "/healthz",                  true,  false, false, Retry::kYes},
    {"ready",            "GET",    "/readyz",                   true,  false, false, Retry::kYes},
    {"metrics",          "GET",    "/metrics",                  true,  false, true,  Retry::kYes},
    {"models",           "GET",    "/v1/models",                true,  false, true,  Retry::kYes},
    {"skeleton",         "GET",    "/v1/skeleton",              true,  false, true,  Retry::kYes},
    {"estimate",         "POST",   "/v1/estimate",              true,  false, true,  Retry::kYes},
    {"convert",          "POST",   "/v1/bvh",                   true,  false, true,  Retry::kYes},
    {"session.open",     "POST",   "/v1/sessions",              true,  false, true,  Retry::kNo},
    {"session.append",   "POST",   "/v1/sessions/{id}/frames",  true,  true,  true,  Retry::kWhenNumbered},
    {"session.bvh",      "GET",    "/v1/sessions/{id}/bvh",     true,  true,  true,  Retry::kYes},
    {"session.people",   "GET",    "/v1/sessions/{id}/people",  true,  true,  true,  Retry::kYes},
    {"session.close",    "DELETE", "/v1/sessions/{id}",         true,  true,  true,  Retry::kYes},
    {"sessions.list",    "GET",    "/v1/sessions",              false, false, true,  Retry::kYes},
    {"session.events",   "GET",    "/v1/sessions/{id}/events",  false, true,  true,  Retry::kYes},
    {"viewer",           "GET",    "/viewer",                   false, false, true,  Retry::kYes},
    {"viewer.file",      "GET",    "/viewer/{file}",            false, false, true,  Retry::kYes},
};

// The row named `name`, or nullptr.
constexpr const Operation* FindOperation(std::string_view name) {
  for (const Operation& op : kOperations) {
    if (name == op.name) return &op;
  }
  return nullptr;
}

// The ZeroMQ row named `name`, or nullptr (HTTP-only rows are no ZeroMQ op).
constexpr const Operation* FindZmqOperation(std::string_view name) {
  const Operation* op = FindOperation(name);
  return op && op->zmq ? op : nullptr;
}

// "health, ready, ...": the ZeroMQ ops, for messages that list them.
inline std::string ZmqOperationList() {
  std::string out;
  for (const Operation& op : kOperations) {
    if (op.zmq) out += (out.empty() ? "" : ", ") + std::string(op.name);
  }
  return out;
}

// `path` with {id} replaced by `session` (a client's request target).
inline std::string SessionPath(const Operation& op, const std::string& session) {
  std::string path = op.path;
  if (const size_t at = path.find("{id}"); at != std::string::npos) path.replace(at, 4, session);
  return path;
}

}  // namespace mocapnet::proto
