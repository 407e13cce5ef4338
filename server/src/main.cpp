// mocapnet-server: serves the estimator over HTTP/JSON and ZeroMQ until
// SIGINT or SIGTERM, then stops gracefully (exit 0).
#include <pthread.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <variant>
#include <vector>

#include "args.h"
#include "log.h"
#include "mocapnet/models_folder.h"
#include "mocapnet/server/server.h"
#include "redis_store.h"

namespace {

using mocapnet::Result;
using mocapnet::Status;
using mocapnet::server::ServerOptions;
using mocapnet::tools::Args;

// The built viewer (scripts/build-viewer.sh) sits beside the binary: build/bin/viewer/.
std::string DefaultViewerDir() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? "viewer" : (exe.parent_path() / "viewer").string();
}

// What mocapnet-server is told: the Server's options and the process's own.
struct Settings {
  ServerOptions server;
  int drain_seconds = 0;  // on SIGTERM: how long /readyz answers 503 before the server stops
};

// Every option's default: the fields' defaults, the folders found at run time.
Settings Defaults() {
  Settings s;
  s.server.models_dir = mocapnet::DefaultModelsFolder();
  s.server.viewer_dir = DefaultViewerDir();
  return s;
}

// The field an option sets; its type says how the value is read.
template <class T>
using Field = T& (*)(Settings&);
using AnyField = std::variant<Field<int>, Field<size_t>, Field<std::chrono::seconds>, Field<std::chrono::milliseconds>,
                              Field<double>, Field<std::string>, Field<bool>, Field<mocapnet::WeightKind>>;
#define FIELD(member) [](Settings& s) -> auto& { return s.member; }

// One row per option, as redis declares its configuration: flag, environment
// variable, bounds of a number, the words a text or an on/off switch takes
// (nullptr: any text; a bool without words is a flag), the field it sets
// (whose value in Defaults() is the option's default), help. --help,
// the environment, parsing and the errors all come from these rows.
struct OptionRow {
  const char* flag;
  const char* env;
  double lo, hi;
  const char* words;
  AnyField field;
  const char* help;
};


const OptionRow kOptions[] = {
    {"--models", mocapnet::kModelsFolderEnv, 0, 0, nullptr, FIELD(server.models_dir),
     "folder of lambda-<L>/ model directories, every one loaded; unset, the first of ./models,\n"
     "                          models/ beside bin/ and the source tree's models/ that holds a model"},
    {"--weights", "MOCAPNET_WEIGHTS", 0, 0, nullptr, FIELD(server.weights),
     "how the networks hold their weights: fp32, bf16 or int8 (server/README.md, \"Weights\")"},
    {"--http", "MOCAPNET_HTTP", 0, 0, nullptr, FIELD(server.http),
     "HTTP address HOST:PORT (port 0: any free port; 'off' disables HTTP)"},
    {"--zmq", "MOCAPNET_ZMQ", 0, 0, nullptr, FIELD(server.zmq),
     "ZeroMQ ROUTER endpoint (port 0: any free port; 'off' disables ZeroMQ)"},
    {"--threads", "MOCAPNET_THREADS", 1, 1024, nullptr, FIELD(server.http_threads),
     "HTTP connections served at once (worker threads)"},
    {"--zmq-threads", "MOCAPNET_ZMQ_THREADS", 1, 1024, nullptr, FIELD(server.zmq_threads),
     "ZeroMQ requests handled at once (worker threads)"},
    {"--batch", "MOCAPNET_BATCH", 0, 0, "on off", FIELD(server.batching.enabled),
     "dynamic batching of concurrent requests: on or off"},
    {"--max-batch", "MOCAPNET_MAX_BATCH", 1, 4096, nullptr, FIELD(server.batching.max_batch_frames),
     "frames per forward pass, at most"},
    {"--max-wait-us", "MOCAPNET_MAX_WAIT_US", 0, 1000000, nullptr, FIELD(server.batching.max_wait_us),
     "microseconds a batch waits for more requests after its oldest arrived"},
    {"--batch-pacing", "MOCAPNET_BATCH_PACING", 0, 0, "on off", FIELD(server.batching.pacing),
     "a batch smaller than half the recent load waits for the rest, at most one batch's time: on or off"},
    {"--compute-threads", "MOCAPNET_COMPUTE_THREADS", 1, 256, nullptr, FIELD(server.batching.workers),
     "threads running forward passes, per lambda"},
    {"--max-body", "MOCAPNET_MAX_BODY", 1024, 1 << 30, nullptr, FIELD(server.max_body_bytes),
     "largest HTTP body or ZeroMQ message, bytes"},
    {"--max-frames-per-request", "MOCAPNET_MAX_FRAMES_PER_REQUEST", 1, 1000000, nullptr,
     FIELD(server.max_frames_per_request), "frames in one request, at most"},
    {"--max-sessions", "MOCAPNET_MAX_SESSIONS", 1, 1000000, nullptr, FIELD(server.sessions.max_sessions),
     "streaming sessions open at once"},
    {"--max-session-frames", "MOCAPNET_MAX_SESSION_FRAMES", 1, 10000000, nullptr, FIELD(server.sessions.max_frames),
     "frames one session may hold (a \"people\": \"all\" session: person-frames)"},
    {"--session-idle", "MOCAPNET_SESSION_IDLE", 1, 86400 * 7, nullptr, FIELD(server.sessions.idle_timeout),
     "seconds without requests after which a session is closed"},
    {"--session-store", "MOCAPNET_SESSION_STORE", 0, 0, nullptr, FIELD(server.session_store),
     "where sessions live: memory (this process) or redis://HOST:PORT[/DB], a Redis shared by\n"
     "                          every replica, so that any replica continues any session"},
    {"--reorder-wait-ms", "MOCAPNET_REORDER_WAIT_MS", 0, 600000, nullptr, FIELD(server.reorder_wait),
     "how long an append numbered with first_frame waits for earlier appends"},
    {"--read-timeout", "MOCAPNET_READ_TIMEOUT", 1, 3600, nullptr, FIELD(server.http_read_timeout_s),
     "seconds an HTTP request's head and body may take to arrive, from its first byte"},
    {"--max-request-bytes", "MOCAPNET_MAX_REQUEST_BYTES", 1024, 1 << 30, nullptr, FIELD(server.max_request_bytes),
     "request bodies and queued ZeroMQ messages held at once, bytes (at least --max-body;\n"
     "                          beyond it 503 server_busy)"},
    {"--max-unread-zmq-bytes", "MOCAPNET_MAX_UNREAD_ZMQ_BYTES", 8192, 1 << 30, nullptr,
     FIELD(server.max_unread_zmq_bytes),
     "ZeroMQ replies sent and not yet read by their peers, bytes, all peers together (one peer:\n"
     "                          an eighth); a peer past its share has its requests dropped"},
    {"--max-connections-per-client", "MOCAPNET_MAX_CONNECTIONS_PER_CLIENT", 1, 1000000, nullptr,
     FIELD(server.max_connections_per_client),
     "HTTP connections one client address may hold open (not with --trust-forwarded-for)"},
    {"--max-sessions-per-client", "MOCAPNET_MAX_SESSIONS_PER_CLIENT", 1, 1000000, nullptr,
     FIELD(server.sessions.max_per_client), "streaming sessions one client (API key, or address) may have open"},
    {"--api-keys-file", "MOCAPNET_API_KEYS_FILE", 0, 0, nullptr, FIELD(server.access.keys_file),
     "file of API keys, one per line; then every route but /healthz and /readyz\n"
     "                          needs 'Authorization: Bearer <key>' (ZeroMQ: a \"key\" field)"},
    {"--api-keys", "MOCAPNET_API_KEYS", 0, 0, nullptr, FIELD(server.access.keys),
     "API keys separated by commas (prefer the file: the environment is less exposed\n"
     "                          than a command line, a file with mode 0600 less than both)"},
    {"--rate-limit", "MOCAPNET_RATE_LIMIT", 0, 1e6, nullptr, FIELD(server.access.rate_per_second),
     "requests per second per client (0: no limit); beyond it 429 with Retry-After"},
    {"--rate-burst", "MOCAPNET_RATE_BURST", 1, 1000000, nullptr, FIELD(server.access.burst),
     "requests a client may send at once before the rate applies"},
    {"--trust-forwarded-for", "MOCAPNET_TRUST_FORWARDED_FOR", 0, 0, nullptr, FIELD(server.trust_forwarded_for),
     "behind a proxy (nginx, docker/): a client is the first address of\n"
     "                          X-Forwarded-For, not the proxy (only when every request comes through it)"},
    {"--max-event-streams", "MOCAPNET_MAX_EVENT_STREAMS", 0, 1023, nullptr, FIELD(server.max_event_streams),
     "GET /v1/sessions/{id}/events streams open at once, all clients, and at most half of\n"
     "                          --threads (each holds an HTTP thread); beyond it 503 too_many_streams"},
    {"--viewer", "MOCAPNET_VIEWER", 0, 0, "on off auto", FIELD(server.viewer),
     "the browser viewer at GET /viewer: on, off, or auto (on when --http is a\n"
     "                          loopback address)"},
    {"--viewer-dir", "MOCAPNET_VIEWER_DIR", 0, 0, nullptr, FIELD(server.viewer_dir),
     "the built viewer's files (scripts/build.sh puts them beside the binary)"},
    {"--drain-seconds", "MOCAPNET_DRAIN_SECONDS", 0, 3600, nullptr, FIELD(drain_seconds),
     "on SIGTERM, first answer /readyz with 503 and refuse new sessions for this\n"
     "                          long, so a load balancer stops routing here, then stop"},
    {"--log-level", "MOCAPNET_LOG_LEVEL", 0, 0, nullptr, FIELD(server.log.level), "debug, info, warn, error or off"},
    {"--log-json", "MOCAPNET_LOG_JSON", 0, 0, nullptr, FIELD(server.log.json),
     "log one JSON object per line instead of text"},
};
#undef FIELD

template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};
// Spelled out for clang before 17 (scripts/tsan.sh's clang-14), which does not deduce aggregates' arguments.
template <class... F>
Overloaded(F...) -> Overloaded<F...>;

std::vector<std::string> Words(const char* text) {
  std::vector<std::string> out;
  std::istringstream in(text ? text : "");
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

// "on or off", "on, off or auto".
std::string Alternatives(const std::vector<std::string>& words) {
  std::string out;
  for (size_t i = 0; i < words.size(); ++i) out += (i == 0 ? "" : i + 1 == words.size() ? " or " : ", ") + words[i];
  return out;
}

std::string DefaultText(const OptionRow& row, Settings defaults) {
  return std::visit(Overloaded{[&](Field<bool> f) { return row.words ? std::string(f(defaults) ? "on" : "off") : ""; },
                               [&](Field<std::string> f) { return f(defaults); },
                               [&](Field<mocapnet::WeightKind> f) { return std::string(mocapnet::WeightKindName(f(defaults))); },
                               [&](Field<double> f) {
                                 std::ostringstream text;
                                 text << f(defaults);
                                 return text.str();
                               },
                               [&](auto f) {
                                 if constexpr (requires { f(defaults).count(); }) {
                                   return std::to_string(f(defaults).count());
                                 } else {
                                   return std::to_string(f(defaults));
                                 }
                               }},
                    row.field);
}

void DeclareOptions(Args* args) {
  const Settings defaults = Defaults();
  for (const OptionRow& row : kOptions) {
    const int arity = std::holds_alternative<Field<bool>>(row.field) && !row.words ? 0 : 1;
    args->Option(row.flag, arity, DefaultText(row, defaults), row.help).FromEnv(row.flag, row.env);
  }
}

// Sets the row's field from the command line or the environment; errors name the option and the value.
Status ReadRow(const OptionRow& row, const Args& args, Settings* s) {
  if (!args.Has(row.flag)) return Status::Ok();
  const std::string text = args.Get(row.flag);
  const std::vector<std::string> words = Words(row.words);
  if (row.words && std::find(words.begin(), words.end(), text) == words.end()) {
    return Status::InvalidArgument(args.Label(row.flag) + ": expected " + Alternatives(words) + ", got '" + text + "'");
  }
  auto integer = [&](auto set) -> Status {
    Result<int> v = args.Integer(row.flag, static_cast<long>(row.lo), static_cast<long>(row.hi));
    if (v.ok()) set(*v);
    return v.status();
  };
  return std::visit(Overloaded{[&](Field<bool> f) {
                                 f(*s) = !row.words || text == "on";
                                 return Status::Ok();
                               },
                               [&](Field<std::string> f) {
                                 f(*s) = text;
                                 return Status::Ok();
                               },
                               [&](Field<mocapnet::WeightKind> f) {
                                 Result<mocapnet::WeightKind> v = mocapnet::ParseWeightKind(text, args.Label(row.flag));
                                 if (v.ok()) f(*s) = *v;
                                 return v.status();
                               },
                               [&](Field<double> f) {
                                 Result<double> v = args.Number(row.flag, row.lo, row.hi);
                                 if (v.ok()) f(*s) = *v;
                                 return v.status();
                               },
                               [&](auto f) {
                                 using T = std::remove_reference_t<decltype(f(*s))>;
                                 return integer([&](int v) { f(*s) = T(v); });
                               }},
                    row.field);
}

Result<Settings> ReadOptions(const Args& args) {
  Settings s = Defaults();
  for (const OptionRow& row : kOptions) MOCAPNET_RETURN_IF_ERROR(ReadRow(row, args, &s));
  ServerOptions& o = s.server;
  if (o.http == "off") o.http = "";
  if (o.zmq == "off") o.zmq = "";
  if (o.session_store != "memory") {
    Result<mocapnet::server::RedisAddress> store = mocapnet::server::ParseRedisUrl(o.session_store, args.Label("--session-store"));
    if (!store.ok()) return store.status();
  }
  if (o.max_request_bytes < o.max_body_bytes) {
    return Status::InvalidArgument("--max-request-bytes (" + std::to_string(o.max_request_bytes) +
                                   ") must be at least --max-body (" + std::to_string(o.max_body_bytes) + ")");
  }
  if (Result<mocapnet::server::LogLevel> level = mocapnet::server::ParseLogLevel(o.log.level); !level.ok()) {
    return Status::InvalidArgument(args.Label("--log-level") + ": " + level.status().message());
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  Args args("mocapnet-server [options]",
            "Serves 2D keypoints -> BVH motion over HTTP/JSON and ZeroMQ with every model under --models.\n"
            "Binds to 127.0.0.1 unless told otherwise. Every option can also be set by the environment\n"
            "variable in brackets; a command-line value wins. SIGINT or SIGTERM stops it gracefully.");
  DeclareOptions(&args);
  if (int code = args.ParseOrExit("mocapnet-server", std::vector<std::string>(argv + 1, argv + argc)); code >= 0) {
    return code;
  }
  Result<Settings> settings = ReadOptions(args);
  if (!settings.ok()) {
    std::fprintf(stderr, "mocapnet-server: %s\n", settings.status().message().c_str());
    return 2;
  }
  const ServerOptions& options = settings->server;
  mocapnet::server::Logger log(*mocapnet::server::ParseLogLevel(options.log.level), options.log.json, options.log.out);

  // Signals go to this thread only (sigwait below), never to a serving thread.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);  // a client that hangs up mid-reply is not a reason to die

  Result<std::unique_ptr<mocapnet::server::Server>> server = mocapnet::server::Server::Start(options);
  if (!server.ok()) {
    log.Log(mocapnet::server::LogLevel::kError, "start_failed", {{"error", server.status().message()}});
    std::fprintf(stderr, "mocapnet-server: %s\n", server.status().message().c_str());
    return 1;
  }
  int signal_number = 0;
  sigwait(&stop_signals, &signal_number);
  log.Log(mocapnet::server::LogLevel::kInfo, "signal", {{"signal", signal_number == SIGINT ? "SIGINT" : "SIGTERM"}});
  if (settings->drain_seconds > 0) {
    (*server)->Drain();
    // A second signal ends the drain at once.
    timespec wait{settings->drain_seconds, 0};
    sigtimedwait(&stop_signals, nullptr, &wait);
  }
  (*server)->Stop();
  return 0;
}
