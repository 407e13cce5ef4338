#include "http_front.h"

#include <malloc.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <optional>
#include <string_view>
#include <thread>
#include <tuple>

#include "mocapnet/keypoint_json.h"
#include "mocapnet/proto/operations.h"
#include "thread_name.h"

namespace mocapnet::server {

namespace {

const char* kJson = "application/json";
const char* kSessionIdHeader = "X-Mocapnet-Session-Id";

// Whether `value` starts with the authentication scheme `scheme` (lowercase)
// and a space; schemes are case-insensitive (RFC 9110 11.1).
bool HasScheme(const std::string& value, std::string_view scheme) {
  return value.size() > scheme.size() && value[scheme.size()] == ' ' &&
         std::equal(scheme.begin(), scheme.end(), value.begin(),
                    [](char a, char b) { return a == std::tolower(static_cast<unsigned char>(b)); });
}

// RFC 4648 base64 (padding optional); nullopt for any other character.
std::optional<std::string> DecodeBase64(std::string_view text) {
  std::string out;
  unsigned bits = 0;
  int count = 0;
  for (const char c : text) {
    int v = c >= 'A' && c <= 'Z' ? c - 'A' : c >= 'a' && c <= 'z' ? c - 'a' + 26 : c >= '0' && c <= '9' ? c - '0' + 52
          : c == '+' ? 62 : c == '/' ? 63 : c == '=' ? -2 : -1;
    if (v == -1) return std::nullopt;
    if (v == -2) break;
    bits = (bits << 6) | static_cast<unsigned>(v);
    if ((count += 6) >= 8) out.push_back(static_cast<char>((bits >> (count -= 8)) & 0xFF));
  }
  return out;
}

// The key a request presents: "Authorization: Bearer <key>", or, from a
// browser (which cannot send Bearer by itself: the viewer's page and its
// event stream), "Authorization: Basic" of any user name and the key as
// the password (RFC 7617). "" when neither.
std::string PresentedKey(const std::string& value) {
  const bool bearer = HasScheme(value, "bearer");
  if (!bearer && !HasScheme(value, "basic")) return "";
  const size_t start = value.find_first_not_of(' ', value.find(' '));
  const std::string credentials = start == std::string::npos ? "" : value.substr(start);
  if (bearer) return credentials;
  const std::optional<std::string> decoded = DecodeBase64(credentials);
  const size_t colon = decoded ? decoded->find(':') : std::string::npos;
  return colon == std::string::npos ? "" : decoded->substr(colon + 1);
}

// The first address of X-Forwarded-For (the original client, as a proxy
// in front of the server writes it), or "".
std::string ForwardedFor(const std::string& value) {
  const size_t end = value.find(',');
  const std::string first = value.substr(0, end);
  const size_t a = first.find_first_not_of(' '), b = first.find_last_not_of(' ');
  return a == std::string::npos ? "" : first.substr(a, b - a + 1).substr(0, 64);
}

// Header names compare without case (RFC 9110 5.1).
bool SameName(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

std::string_view TrimSpace(std::string_view s) {
  const size_t a = s.find_first_not_of(" \t");
  return a == std::string_view::npos ? std::string_view() : s.substr(a, s.find_last_not_of(" \t") - a + 1);
}

// The JSON error for a status the library set by itself.
Reply LibraryError(const httplib::Request& req, int status) {
  switch (status) {
    case 404: return ErrorReply(404, "not_found", "no route " + req.method + " " + req.path.substr(0, 200));
    case 413:
      // cpp-httplib caps form-encoded bodies (curl --data's default type) at 8 KiB.
      if (req.get_header_value("Content-Type").starts_with("application/x-www-form-urlencoded")) {
        return ErrorReply(413, "body_too_large",
                          "form-encoded bodies are limited to 8192 bytes: send the JSON with "
                          "Content-Type: application/json");
      }
      return ErrorReply(413, "body_too_large", "the request body is larger than the server's limit");
    case 400: return ErrorReply(400, "invalid_request", "malformed HTTP request");
    case 414: return ErrorReply(414, "uri_too_long", "the request target is too long");
    // Any other status the library sets (416 for an unsatisfiable Range) keeps a documented code.
    default: return ErrorReply(status, "invalid_request", "the HTTP request could not be served (status " +
                                                              std::to_string(status) + ")");
  }
}

// A request read by http_wire.h, replayed to cpp-httplib from memory; the
// reply goes to the client through the Connection (bounded writes).
class ReplayStream : public httplib::Stream {
 public:
  ReplayStream(const WireRequest& request, Connection* connection, const std::string& address, int port)
      : head_(request.head), body_(request.body), connection_(connection), address_(address), port_(port) {}

  bool is_readable() const override { return offset_ < head_.size() + body_.size(); }
  bool is_writable() const override { return true; }
  ssize_t read(char* ptr, size_t size) override {
    const std::string_view from = offset_ < head_.size() ? head_.substr(offset_) : body_.substr(offset_ - head_.size());
    const size_t n = std::min(size, from.size());
    std::copy_n(from.data(), n, ptr);
    offset_ += n;
    return static_cast<ssize_t>(n);
  }
  // The library writes a reply's head and its body apart: the head is held
  // and goes out with the body's first piece (one send, one TCP segment for
  // a small reply, rather than two wakeups of the client); Flush() sends a
  // head that no body followed.
  ssize_t write(const char* ptr, size_t size) override {
    if (!head_written_) {
      head_written_ = true;
      held_.assign(ptr, size);
      return static_cast<ssize_t>(size);
    }
    if (!held_.empty() && size <= kCoalesceBytes) {
      held_.append(ptr, size);
      return Flush() ? static_cast<ssize_t>(size) : -1;
    }
    if (!Flush()) return -1;
    return connection_->Write(ptr, size) ? static_cast<ssize_t>(size) : -1;
  }
  bool Flush() {
    const bool written = held_.empty() || connection_->Write(held_.data(), held_.size());
    held_.clear();
    return written;
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = address_;
    port = port_;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override { SocketAddress(connection_->fd(), false, &ip, &port); }
  socket_t socket() const override { return connection_->fd(); }

  // The numeric address of a socket's peer (or its own end).
  static void SocketAddress(int fd, bool peer, std::string* ip, int* port) {
    sockaddr_storage addr{};
    socklen_t len = sizeof addr;
    const int got = peer ? ::getpeername(fd, reinterpret_cast<sockaddr*>(&addr), &len)
                         : ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    char host[NI_MAXHOST] = "", service[NI_MAXSERV] = "0";
    if (got == 0) {
      ::getnameinfo(reinterpret_cast<sockaddr*>(&addr), len, host, sizeof host, service, sizeof service,
                    NI_NUMERICHOST | NI_NUMERICSERV);
    }
    *ip = host;
    *port = std::atoi(service);
  }

 private:
  const std::string_view head_, body_;
  Connection* const connection_;
  const std::string& address_;
  const int port_;
  size_t offset_ = 0;
  bool head_written_ = false;
  std::string held_;  // written, not yet sent
  // A body piece up to this size is copied behind the held head; a larger one is sent on its own.
  static constexpr size_t kCoalesceBytes = 64 << 10;
};

// The socket of the connection this thread serves (ServeConnection): the
// library hands a route's handler the request, not its socket, and an event
// stream sets its socket's send buffer.
thread_local int tls_connection_fd = -1;

// Bodies at least this large are followed by malloc_trim: glibc keeps freed
// memory of large requests otherwise (RSS 228 MB -> 1.7 GB over 54 rejected
// 8 MiB requests, issue 25), though every byte of it is free.
constexpr size_t kTrimAfterBodyBytes = 1 << 20;

// The library's regular expression of a route: {id} is one path segment,
// {file} a viewer file below /viewer/; /viewer is served with a trailing
// slash too (the page's relative links then resolve below it).
std::string Pattern(const std::string& path) {
  if (path == "/viewer") return "/viewer/?";
  std::string pattern = path;
  for (const auto& [name, expression] : {std::pair<std::string, std::string>{"{id}", "([^/]+)"},
                                         {"{file}", "([A-Za-z0-9._/-]+)"}}) {
    if (const size_t at = pattern.find(name); at != std::string::npos) pattern.replace(at, name.size(), expression);
  }
  return pattern;
}

}  // namespace

bool ListeningServer::Process(httplib::Stream& stream, bool close_connection) {
  bool closed = false;
  const bool written = process_request(stream, close_connection, closed, [](httplib::Request&) {});
  return written && !closed && !close_connection;
}

bool ListeningServer::process_and_close_socket(socket_t sock) {
  serve(sock);
  ::shutdown(sock, SHUT_RDWR);
  ::close(sock);
  return true;
}

HttpFront::HttpFront(Service* service, Metrics* metrics, Logger* log)
    : service_(service), metrics_(metrics), log_(log) {
  const ServerOptions& o = service->options();
  const int threads = o.http_threads;
  http_.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  http_.set_payload_max_length(o.max_body_bytes);
  wire_.max_body_bytes = o.max_body_bytes;
  wire_.request_timeout = std::chrono::seconds(o.http_read_timeout_s);
  wire_.write_timeout = std::chrono::seconds(o.http_read_timeout_s);
  // The Keep-Alive header the library writes says how long an idle
  // connection is kept (wire_.idle_timeout).
  const auto idle_seconds = std::chrono::duration_cast<std::chrono::seconds>(wire_.idle_timeout).count();
  http_.set_keep_alive_timeout(idle_seconds);
  http_.set_keep_alive_max_count(kRequestsPerConnection);
  keep_alive_ = "timeout=" + std::to_string(idle_seconds) + ", max=" + std::to_string(kRequestsPerConnection);
  for (const proto::Operation& op : proto::kOperations) {
    if (std::string_view(op.name) == "estimate") estimate_row_ = &op;
  }
  http_.set_tcp_nodelay(true);
  http_.serve = [this](int fd) { ServeConnection(fd); };

  // A request body as JSON (an empty body reads as {}), or the refusal.
  auto body_json = [this](const httplib::Request& req, json* body) { return BodyJson(req.body, body); };
  auto with_body = [body_json](Reply (Service::*op)(const json&), Service* s) {
    return [op, s, body_json](const httplib::Request& req, const std::string&) {
      json body;
      if (std::optional<Reply> refused = body_json(req, &body)) return *refused;
      return (s->*op)(body);
    };
  };
  auto with_id = [](Reply (Service::*op)(const std::string&, const std::string&), Service* s) {
    return [op, s](const httplib::Request& req, const std::string& client) { return (s->*op)(req.matches[1], client); };
  };
  auto without_body = [](Reply (Service::*op)() const, Service* s) {
    return [op, s](const httplib::Request&, const std::string&) { return (s->*op)(); };
  };
  // Each operation's handler, by its name in proto::kOperations (which gives its method and path).
  const std::map<std::string_view, Operation> handlers = {
      {"health", without_body(&Service::Health, service_)},
      {"ready", without_body(&Service::Ready, service_)},
      {"metrics", without_body(&Service::MetricsText, service_)},
      {"models", without_body(&Service::Models, service_)},
      {"skeleton", without_body(&Service::Skeleton, service_)},
      {"estimate", [this](const httplib::Request& req, const std::string&) { return Estimate(req.body); }},
      {"convert", with_body(&Service::Convert, service_)},
      // A load balancer that routes sessions by id proposes the id in a header
      // (docker/nginx.conf), so that the session is created where its id hashes.
      {"session.open",
       [this, body_json](const httplib::Request& req, const std::string& client) {
         json body;
         if (std::optional<Reply> refused = body_json(req, &body)) return *refused;
         if (req.has_header(kSessionIdHeader) && body.is_object()) body["session"] = req.get_header_value(kSessionIdHeader);
         return service_->OpenSession(body, client);
       }},
      {"session.append",
       [this, body_json](const httplib::Request& req, const std::string& client) {
         json body;
         if (std::optional<Reply> refused = body_json(req, &body)) return *refused;
         return service_->AppendFrames(req.matches[1], body, client);
       }},
      {"session.bvh",
       [this](const httplib::Request& req, const std::string& client) {
         json query = json::object();
         if (req.get_param_value_count("person") > 1) {
           return ErrorReply(400, "invalid_request", "person is given more than once; give one person id");
         }
         if (req.has_param("person")) query["person"] = req.get_param_value("person");
         return service_->SessionBvh(req.matches[1], query, client);
       }},
      {"session.people", with_id(&Service::SessionPeople, service_)},
      {"session.close", with_id(&Service::CloseSession, service_)},
      {"sessions.list",
       [this](const httplib::Request&, const std::string& client) { return service_->ListSessions(client); }},
      {"session.events", with_id(&Service::OpenEvents, service_)},
      {"viewer", [this](const httplib::Request&, const std::string&) { return viewer_.Get(""); }},
      {"viewer.file",
       [this](const httplib::Request& req, const std::string&) { return viewer_.Get(req.matches[1]); }},
  };
  viewer_.Load(o.viewer, o.viewer_dir, o.http);
  for (const proto::Operation& op : proto::kOperations) {
    if (op.method) Route(op, handlers.at(op.name));
  }

  http_.set_error_handler([this](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;  // a Service reply already
    const Reply reply = LibraryError(req, res.status);
    metrics_->CountRequest("http", "unmatched", reply.status, 0);
    metrics_->CountError("http", "unmatched", reply.error_code());
    Send(reply, res);
  });
  http_.set_exception_handler([this](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    Send(InternalError(ep), res);
  });
}

Reply HttpFront::InternalError(std::exception_ptr ep) const {
  std::string what = "unknown exception";
  try {
    if (ep) std::rethrow_exception(ep);
  } catch (const std::exception& e) {
    what = e.what();
  } catch (...) {
  }
  log_->Log(LogLevel::kError, "http_exception", {{"what", what}});
  return ErrorReply(500, "internal", "internal error: " + what);
}

std::string HttpFront::ClientAddress(const std::string& peer, const std::string& forwarded_for) const {
  if (service_->options().trust_forwarded_for) {
    if (std::string forwarded = ForwardedFor(forwarded_for); !forwarded.empty()) return forwarded;
  }
  return peer;
}

bool HttpFront::OpenConnection(const std::string& address) {
  if (service_->options().trust_forwarded_for) return true;  // every connection is the proxy's
  MutexLock lock(&connections_mutex_);
  int& open = connections_[address];
  if (open >= service_->options().max_connections_per_client) return false;
  ++open;
  return true;
}

void HttpFront::CloseConnection(const std::string& address) {
  if (service_->options().trust_forwarded_for) return;
  MutexLock lock(&connections_mutex_);
  if (const auto it = connections_.find(address); it != connections_.end() && --it->second <= 0) connections_.erase(it);
}

void HttpFront::ServeConnection(int fd) {
  // The library's pool starts its threads; each is named when it first serves.
  thread_local const bool named = (NameThisThread("mn-http-conn"), true);
  (void)named;
  std::string address;
  int port = 0;
  ReplayStream::SocketAddress(fd, true, &address, &port);
  Connection connection(fd, wire_, &stopping_, &service_->request_bytes());
  tls_connection_fd = fd;
  auto refuse = [&](const WireError& e) {
    metrics_->CountRequest("http", "unmatched", e.status, 0);
    metrics_->CountError("http", "unmatched", e.code);
    connection.WriteError(e, ErrorReply(e.status, e.code, e.message).body.dump(-1, ' ', false, json::error_handler_t::replace) + "\n");
  };
  if (!OpenConnection(address)) {
    refuse(WireError{503, "too_many_connections",
                     "client " + address + " has " + std::to_string(service_->options().max_connections_per_client) +
                         " HTTP connections open, its limit; reuse one (keep-alive) or close one",
                     1});
    return;
  }
  bool open = true, counted = true;  // counted: the connection holds one of its client's slots
  for (int served = 1; open; ++served) {
    WireRequest request;
    WireError error;
    const Connection::Read read = connection.Next(&request, &error);
    if (read == Connection::Read::kEnded) break;
    if (read == Connection::Read::kRefused) {
      refuse(error);
      break;
    }
    // The last request the Keep-Alive header allows is answered with "Connection: close".
    const bool last = stopping_ || served >= kRequestsPerConnection;
    if (last) {
      // A client told to close connects again as soon as it reads the reply:
      // the slot goes back before the reply is written, so that the new
      // connection is not refused 503 too_many_connections meanwhile.
      CloseConnection(address);
      counted = false;
    }
    if (const std::optional<DirectRequest> direct = DirectRequest::Of(request.head, estimate_row_->path)) {
      open = AnswerDirect(*direct, request.body, address, last, &connection);
    } else {
      ReplayStream stream(request, &connection, address, port);
      const bool keep = http_.Process(stream, last);
      open = stream.Flush() && keep;
    }
    const bool large = request.body.size() >= kTrimAfterBodyBytes;
    request = WireRequest{};
    if (large) malloc_trim(0);
  }
  if (counted) CloseConnection(address);
}

void HttpFront::Route(const proto::Operation& row, Operation op) {
  const std::string route = row.path;
  const bool probe = !row.needs_key;  // orchestrators probe without keys
  httplib::Server::Handler handler = [this, route, op, probe](const httplib::Request& req, httplib::Response& res) {
    const auto start = std::chrono::steady_clock::now();
    const Reply reply = Answer(probe, req.get_header_value("Authorization"), req.remote_addr,
                               req.get_header_value("X-Forwarded-For"),
                               [&](const std::string& client) { return op(req, client); });
    Send(reply, res);
    Count(route, req.method, reply, start);
  };
  const std::string m = row.method, pattern = Pattern(row.path);
  if (m == "GET") http_.Get(pattern, handler);
  else if (m == "POST") http_.Post(pattern, handler);
  else http_.Delete(pattern, handler);
}

Reply HttpFront::Answer(bool probe, const std::string& authorization, const std::string& peer,
                        const std::string& forwarded_for, const std::function<Reply(const std::string&)>& op) {
  std::string client;
  if (!probe) {
    if (std::optional<Reply> refused = service_->Admit(PresentedKey(authorization), ClientAddress(peer, forwarded_for), &client)) {
      return *refused;
    }
  }
  return op(client);
}

void HttpFront::Count(const std::string& route, const std::string& method, const Reply& reply,
                      std::chrono::steady_clock::time_point start) const {
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  metrics_->CountRequest("http", route, reply.status, seconds);
  if (reply.status >= 400) metrics_->CountError("http", route, reply.error_code());
  if (log_->Enabled(LogLevel::kDebug)) {
    log_->Log(LogLevel::kDebug, "http_request",
              {{"method", method}, {"route", route}, {"status", reply.status}, {"ms", seconds * 1e3}});
  }
}

std::optional<Reply> HttpFront::BodyJson(std::string_view body, json* out) const {
  if (body.empty()) {
    *out = json::object();
    return std::nullopt;
  }
  return service_->ParseRequest(body, "request body", out);
}

Reply HttpFront::Estimate(std::string_view body) {
  json request;
  if (std::optional<Reply> refused = BodyJson(body, &request)) return *refused;
  return service_->Estimate(request);
}

namespace {

// A JSON reply's text: the text it was written as, or its body dumped into `dumped`.
const std::string& JsonContent(const Reply& reply, std::string* dumped) {
  if (!reply.text.empty()) return reply.text;
  *dumped = reply.body.dump(-1, ' ', false, json::error_handler_t::replace);
  return *dumped;
}

// The headers of a reply beside its content's: Retry-After, the 401 challenges.
std::vector<std::pair<std::string, std::string>> ReplyHeaders(const Reply& reply) {
  std::vector<std::pair<std::string, std::string>> headers;
  if (reply.retry_after_s > 0) headers.emplace_back("Retry-After", std::to_string(reply.retry_after_s));
  // Basic too, so that a browser opening /viewer asks for the key (as the
  // password); one challenge per header line, as browsers read them.
  if (reply.status == 401) {
    headers.emplace_back("WWW-Authenticate", "Bearer realm=\"mocapnet\"");
    headers.emplace_back("WWW-Authenticate", "Basic realm=\"mocapnet\"");
  }
  return headers;
}

}  // namespace

std::optional<DirectRequest> DirectRequest::Of(std::string_view head, std::string_view path) {
  // The request line: "POST <path> HTTP/1.x" (http_wire.h let only 1.0 and 1.1 through), CRLF line ends.
  if (!head.starts_with("POST ") || head.substr(5, path.size()) != path) return std::nullopt;
  head.remove_prefix(5 + path.size());
  if (!head.starts_with(" HTTP/1.") || head.size() < 10 || head.substr(9, 2) != "\r\n") return std::nullopt;
  DirectRequest out;
  out.http10 = head[8] == '0';
  head.remove_prefix(11);
  bool connection = false, authorization = false, forwarded_for = false;
  for (size_t end; (end = head.find("\r\n")) != std::string_view::npos && end > 0; head.remove_prefix(end + 2)) {
    const std::string_view line = head.substr(0, end);
    const size_t colon = line.find(':');
    const std::string_view name = line.substr(0, colon);
    const std::string_view value = colon == std::string_view::npos ? "" : TrimSpace(line.substr(colon + 1));
    if (SameName(name, "Accept-Encoding") || SameName(name, "Content-Encoding") || SameName(name, "Range")) {
      return std::nullopt;
    }
    if (SameName(name, "Content-Type") &&
        (value.starts_with("multipart/form-data") || value.starts_with("application/x-www-form-urlencoded"))) {
      return std::nullopt;
    }
    for (auto [wanted, seen, field] : {std::tuple{"Connection", &connection, &out.connection},
                                       std::tuple{"Authorization", &authorization, &out.authorization},
                                       std::tuple{"X-Forwarded-For", &forwarded_for, &out.forwarded_for}}) {
      if (!*seen && SameName(name, wanted)) {
        *seen = true;
        *field = std::string(value);
      }
    }
  }
  return out;
}

bool HttpFront::AnswerDirect(const DirectRequest& request, std::string_view body, const std::string& address,
                             bool last, Connection* connection) {
  const auto start = std::chrono::steady_clock::now();
  Reply reply;
  bool answered = true;
  try {
    reply = Answer(!estimate_row_->needs_key, request.authorization, address, request.forwarded_for,
                   [&](const std::string&) { return Estimate(body); });
  } catch (...) {
    reply = InternalError(std::current_exception());
    answered = false;  // as the library's exception handler: the route does not count it
  }
  // The head cpp-httplib writes for the same reply: its headers in its (case-insensitive, sorted) order.
  const bool close = last || request.connection == "close";
  std::string dumped;
  const std::string& content = JsonContent(reply, &dumped);
  std::string out;
  out.reserve(content.size() + 256);
  out.append("HTTP/1.1 ").append(std::to_string(reply.status)).append(" ").append(StatusReason(reply.status));
  if (close) out.append("\r\nConnection: close");
  out.append("\r\nContent-Length: ").append(std::to_string(content.size() + 1));
  out.append("\r\nContent-Type: ").append(kJson);
  if (!close) out.append("\r\nKeep-Alive: ").append(keep_alive_);
  for (const auto& [name, value] : ReplyHeaders(reply)) out.append("\r\n").append(name).append(": ").append(value);
  out.append("\r\n\r\n").append(content).append("\n");
  if (answered) Count(estimate_row_->path, "POST", reply, start);  // before the write, as the library's routes count
  return connection->Write(out.data(), out.size()) && !close && !(request.http10 && request.connection != "Keep-Alive");
}

void HttpFront::Send(const Reply& reply, httplib::Response& res) const {
  if (reply.stream) return SendStream(reply.stream, res);
  res.status = reply.status;
  for (const auto& [name, value] : ReplyHeaders(reply)) res.set_header(name.c_str(), value);
  if (!reply.content_type.empty()) {
    if (reply.body.contains("temporal") && reply.body["temporal"].is_string()) {
      res.set_header("X-Mocapnet-Temporal", reply.body["temporal"].get<std::string>());
    }
    if (reply.body.contains("floor") && reply.body["floor"].is_string()) {
      res.set_header("X-Mocapnet-Floor", reply.body["floor"].get<std::string>());
    }
    if (reply.body.contains("proportions") && reply.body["proportions"].is_string()) {
      // "auto: spine=1.020,..." once estimated, as convert's summary.
      const std::string estimated = reply.body.value("proportions_estimated", std::string());
      res.set_header("X-Mocapnet-Proportions",
                     reply.body["proportions"].get<std::string>() + (estimated.empty() ? "" : ": " + estimated));
    }
    if (reply.body.contains("filename")) {
      res.set_header("Content-Disposition",
                     "attachment; filename=\"" + reply.body["filename"].get<std::string>() + "\"");
    }
    if (reply.content_type.starts_with("text/html")) {
      // The viewer's page loads nothing from other hosts (it works offline); the browser holds it to that.
      res.set_header("Content-Security-Policy",
                     "default-src 'self'; img-src 'self' blob: data:; style-src 'self' 'unsafe-inline'");
    }
    res.set_content(reply.file, reply.content_type.c_str());
    return;
  }
  std::string dumped;
  res.set_content(JsonContent(reply, &dumped) + "\n", kJson);
}

namespace {

// The Server-Sent Events text of one batch: frames as "frame" events (id:
// the frame number), frames this subscriber lost as one "skipped" event
// before them, the session's end as "end".
// Whether the client closed its end (a browser never half-closes a stream it reads).
bool HungUp(int fd) {
  pollfd p{fd, POLLRDHUP, 0};
  return ::poll(&p, 1, 0) > 0 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR));
}

std::string EventText(const EventSubscriber::Batch& batch) {
  std::string text;
  if (batch.skipped > 0) text += "event: skipped\ndata: {\"frames\":" + std::to_string(batch.skipped) + "}\n\n";
  for (const SessionEvent& e : batch.events) {
    text += "id: " + std::to_string(e.frame) + "\nevent: frame\ndata: " + *e.data + "\n\n";
  }
  if (batch.ended) text += "event: end\ndata: {\"reason\":\"the session was closed or expired\"}\n\n";
  return text;
}

}  // namespace

void HttpFront::SendStream(std::shared_ptr<EventStream> stream, httplib::Response& res) const {
  // The kernel's buffer for a stream stays small and fixed (no autotuning up
  // to megabytes): a client that lags loses frames from its queue instead.
  const int fd = tls_connection_fd;
  if (fd >= 0) {
    const int bytes = kEventSocketBufferBytes;
    ::setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &bytes, sizeof bytes);
  }
  res.status = 200;
  res.set_header("Cache-Control", "no-store");
  res.set_header("X-Accel-Buffering", "no");  // nginx: pass each event on as it comes
  auto last_write = std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
  auto provider = [this, stream, last_write, fd](size_t offset, httplib::DataSink& sink) {
    if (stopping_) {
      sink.done();
      return true;
    }
    // A client that hung up (a closed tab) frees its stream now, not at the next failed write.
    if (fd >= 0 && HungUp(fd)) return false;
    std::string text;
    bool ended = false;
    if (offset == 0) {
      // retry: how long a browser's EventSource waits before reconnecting.
      const std::string hello = stream->hello().dump(-1, ' ', false, json::error_handler_t::replace);
      text = "retry: 2000\nevent: session\ndata: " + hello + "\n\n";
    } else {
      const EventSubscriber::Batch batch = stream->subscriber().Next(kEventWaitSlice);
      text = EventText(batch);
      ended = batch.ended;
      if (text.empty() && std::chrono::steady_clock::now() - *last_write >= kEventKeepAlive) text = ": keep-alive\n\n";
    }
    // An empty write would end the library's chunked loop: write only text.
    if (!text.empty()) {
      if (!sink.write(text.data(), text.size())) return false;
      *last_write = std::chrono::steady_clock::now();
    }
    if (ended) sink.done();
    return true;
  };
  res.set_chunked_content_provider("text/event-stream", provider);
}

bool ListeningServer::RaiseBacklog(int backlog) { return ::listen(svr_sock_, backlog) == 0; }

Status HttpFront::Bind(const std::string& host_port) {
  const size_t colon = host_port.rfind(':');
  if (colon == std::string::npos || colon == 0) {
    return Status::InvalidArgument("HTTP address '" + host_port + "': expected HOST:PORT");
  }
  const std::string host = host_port.substr(0, colon), port_text = host_port.substr(colon + 1);
  char* end = nullptr;
  const long port = std::strtol(port_text.c_str(), &end, 10);
  if (port_text.empty() || *end != '\0' || port < 0 || port > 65535) {
    return Status::InvalidArgument("HTTP address '" + host_port + "': port must be 0..65535");
  }
  if (port == 0) {
    port_ = http_.bind_to_any_port(host);
    if (port_ <= 0) return Status::Unavailable("cannot bind HTTP to " + host + " (any port)");
  } else {
    if (!http_.bind_to_port(host, static_cast<int>(port))) {
      return Status::Unavailable("cannot bind HTTP to " + host_port + " (in use, or not a local address)");
    }
    port_ = static_cast<int>(port);
  }
  if (!http_.RaiseBacklog(SOMAXCONN)) log_->Log(LogLevel::kWarn, "listen_backlog", {{"backlog", 5}});
  return Status::Ok();
}

void HttpFront::Run() { http_.listen_after_bind(); }

void HttpFront::WaitUntilRunning() const {
  // Bounded: listen_after_bind() may fail at once and never run.
  for (int i = 0; i < 5000 && !http_.is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

void HttpFront::Stop() {
  stopping_ = true;
  http_.stop();
}

}  // namespace mocapnet::server
