// mocapnet-server: serves the estimator over HTTP/JSON and ZeroMQ until
// SIGINT or SIGTERM, then stops gracefully (exit 0).
#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <filesystem>
#include <thread>

#include "args.h"
#include "log.h"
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

std::string DefaultModelsDir() {
  if (std::filesystem::exists("models")) return "models";
  return MOCAPNET_SOURCE_DIR "/models";
}

void DeclareOptions(Args* args) {
  const ServerOptions d;
  const std::string cores = std::to_string(std::max(1u, std::thread::hardware_concurrency()));
  args->Option("--models", 1, DefaultModelsDir(), "folder of lambda-<L>/ model directories; every one is loaded")
      .Option("--weights", 1, std::string(mocapnet::WeightKindName(d.weights)),
              "how the networks hold their weights: fp32, bf16 or int8 (server/README.md, \"Weights\")")
      .Option("--http", 1, d.http, "HTTP address HOST:PORT (port 0: any free port; 'off' disables HTTP)")
      .Option("--zmq", 1, d.zmq, "ZeroMQ ROUTER endpoint (port 0: any free port; 'off' disables ZeroMQ)")
      .Option("--threads", 1, std::to_string(d.http_threads), "HTTP connections served at once (worker threads)")
      .Option("--zmq-threads", 1, std::to_string(d.zmq_threads), "ZeroMQ requests handled at once (worker threads)")
      .Option("--batch", 1, "on", "dynamic batching of concurrent requests: on or off")
      .Option("--max-batch", 1, std::to_string(d.batching.max_batch_frames), "frames per forward pass, at most")
      .Option("--max-wait-us", 1, std::to_string(d.batching.max_wait_us),
              "microseconds a batch waits for more requests after its oldest arrived")
      .Option("--compute-threads", 1, cores, "threads running forward passes, per lambda")
      .Option("--max-body", 1, std::to_string(d.max_body_bytes), "largest HTTP body or ZeroMQ message, bytes")
      .Option("--max-frames-per-request", 1, std::to_string(d.max_frames_per_request), "frames in one request, at most")
      .Option("--max-sessions", 1, std::to_string(d.sessions.max_sessions), "streaming sessions open at once")
      .Option("--max-session-frames", 1, std::to_string(d.sessions.max_frames), "frames one session may hold (a \"people\": \"all\" session: person-frames)")
      .Option("--session-idle", 1, std::to_string(d.sessions.idle_timeout.count()),
              "seconds without requests after which a session is closed")
      .Option("--session-store", 1, d.session_store,
              "where sessions live: memory (this process) or redis://HOST:PORT[/DB], a Redis shared by\n"
              "                          every replica, so that any replica continues any session")
      .Option("--reorder-wait-ms", 1, std::to_string(d.reorder_wait.count()),
              "how long an append numbered with first_frame waits for earlier appends")
      .Option("--read-timeout", 1, std::to_string(d.http_read_timeout_s),
              "seconds an HTTP request's head and body may take to arrive, from its first byte")
      .Option("--max-request-bytes", 1, std::to_string(d.max_request_bytes),
              "request bodies and queued ZeroMQ messages held at once, bytes (at least --max-body;\n"
              "                          beyond it 503 server_busy)")
      .Option("--max-unread-zmq-bytes", 1, std::to_string(d.max_unread_zmq_bytes),
              "ZeroMQ replies sent and not yet read by their peers, bytes, all peers together (one peer:\n"
              "                          an eighth); a peer past its share has its requests dropped")
      .Option("--max-connections-per-client", 1, std::to_string(d.max_connections_per_client),
              "HTTP connections one client address may hold open (not with --trust-forwarded-for)")
      .Option("--max-sessions-per-client", 1, std::to_string(d.sessions.max_per_client),
              "streaming sessions one client (API key, or address) may have open")
      .Option("--api-keys-file", 1, "", "file of API keys, one per line; then every route but /healthz and /readyz\n"
              "                          needs 'Authorization: Bearer <key>' (ZeroMQ: a \"key\" field)")
      .Option("--api-keys", 1, "", "API keys separated by commas (prefer the file: the environment is less exposed\n"
              "                          than a command line, a file with mode 0600 less than both)")
      .Option("--rate-limit", 1, "0", "requests per second per client (0: no limit); beyond it 429 with Retry-After")
      .Option("--rate-burst", 1, std::to_string(d.access.burst), "requests a client may send at once before the rate applies")
      .Option("--trust-forwarded-for", 0, "", "behind a proxy (nginx, docker/): a client is the first address of\n"
              "                          X-Forwarded-For, not the proxy (only when every request comes through it)")
      .Option("--max-event-streams", 1, std::to_string(d.max_event_streams),
              "GET /v1/sessions/{id}/events streams open at once, all clients, and at most half of\n"
              "                          --threads (each holds an HTTP thread); beyond it 503 too_many_streams")
      .Option("--viewer", 1, d.viewer, "the browser viewer at GET /viewer: on, off, or auto (on when --http is a\n"
              "                          loopback address)")
      .Option("--viewer-dir", 1, DefaultViewerDir(), "the built viewer's files (scripts/build.sh puts them beside the binary)")
      .Option("--drain-seconds", 1, "0", "on SIGTERM, first answer /readyz with 503 and refuse new sessions for this\n"
              "                          long, so a load balancer stops routing here, then stop")
      .Option("--log-level", 1, "info", "debug, info, warn, error or off")
      .Option("--log-json", 0, "", "log one JSON object per line instead of text");
  const char* env[][2] = {{"--models", "MOCAPNET_MODELS"},
                          {"--weights", "MOCAPNET_WEIGHTS"},
                          {"--http", "MOCAPNET_HTTP"},
                          {"--zmq", "MOCAPNET_ZMQ"},
                          {"--threads", "MOCAPNET_THREADS"},
                          {"--zmq-threads", "MOCAPNET_ZMQ_THREADS"},
                          {"--batch", "MOCAPNET_BATCH"},
                          {"--max-batch", "MOCAPNET_MAX_BATCH"},
                          {"--max-wait-us", "MOCAPNET_MAX_WAIT_US"},
                          {"--compute-threads", "MOCAPNET_COMPUTE_THREADS"},
                          {"--max-body", "MOCAPNET_MAX_BODY"},
                          {"--max-frames-per-request", "MOCAPNET_MAX_FRAMES_PER_REQUEST"},
                          {"--max-sessions", "MOCAPNET_MAX_SESSIONS"},
                          {"--max-session-frames", "MOCAPNET_MAX_SESSION_FRAMES"},
                          {"--session-idle", "MOCAPNET_SESSION_IDLE"},
                          {"--session-store", "MOCAPNET_SESSION_STORE"},
                          {"--reorder-wait-ms", "MOCAPNET_REORDER_WAIT_MS"},
                          {"--read-timeout", "MOCAPNET_READ_TIMEOUT"},
                          {"--max-request-bytes", "MOCAPNET_MAX_REQUEST_BYTES"},
                          {"--max-unread-zmq-bytes", "MOCAPNET_MAX_UNREAD_ZMQ_BYTES"},
                          {"--max-connections-per-client", "MOCAPNET_MAX_CONNECTIONS_PER_CLIENT"},
                          {"--max-sessions-per-client", "MOCAPNET_MAX_SESSIONS_PER_CLIENT"},
                          {"--api-keys-file", "MOCAPNET_API_KEYS_FILE"},
                          {"--api-keys", "MOCAPNET_API_KEYS"},
                          {"--rate-limit", "MOCAPNET_RATE_LIMIT"},
                          {"--rate-burst", "MOCAPNET_RATE_BURST"},
                          {"--trust-forwarded-for", "MOCAPNET_TRUST_FORWARDED_FOR"},
                          {"--max-event-streams", "MOCAPNET_MAX_EVENT_STREAMS"},
                          {"--viewer", "MOCAPNET_VIEWER"},
                          {"--viewer-dir", "MOCAPNET_VIEWER_DIR"},
                          {"--drain-seconds", "MOCAPNET_DRAIN_SECONDS"},
                          {"--log-level", "MOCAPNET_LOG_LEVEL"},
                          {"--log-json", "MOCAPNET_LOG_JSON"}};
  for (const auto& [option, variable] : env) args->FromEnv(option, variable);
}

Result<ServerOptions> ReadOptions(const Args& args) {
  ServerOptions o;
  o.models_dir = args.Get("--models");
  Result<mocapnet::WeightKind> weights = mocapnet::ParseWeightKind(args.Get("--weights"), args.Label("--weights"));
  if (!weights.ok()) return weights.status();
  o.weights = *weights;
  o.http = args.Get("--http") == "off" ? "" : args.Get("--http");
  o.zmq = args.Get("--zmq") == "off" ? "" : args.Get("--zmq");
  const std::string batch = args.Get("--batch");
  if (batch != "on" && batch != "off") return Status::InvalidArgument("--batch: expected on or off, got '" + batch + "'");
  o.batching.enabled = batch == "on";
  struct IntegerOption {
    const char* name;
    long lo, hi;
    int* out;
  };
  int max_body = 0, max_request_bytes = 0, max_unread_zmq = 0, idle = 0, reorder = 0;
  const IntegerOption integers[] = {
      {"--threads", 1, 1024, &o.http_threads},
      {"--zmq-threads", 1, 1024, &o.zmq_threads},
      {"--max-batch", 1, 4096, &o.batching.max_batch_frames},
      {"--max-wait-us", 0, 1000000, &o.batching.max_wait_us},
      {"--compute-threads", 1, 256, &o.batching.workers},
      {"--max-body", 1024, 1 << 30, &max_body},
      {"--max-request-bytes", 1024, 1 << 30, &max_request_bytes},
      {"--max-unread-zmq-bytes", 8192, 1 << 30, &max_unread_zmq},
      {"--max-connections-per-client", 1, 1000000, &o.max_connections_per_client},
      {"--max-frames-per-request", 1, 1000000, &o.max_frames_per_request},
      {"--max-sessions", 1, 1000000, &o.sessions.max_sessions},
      {"--max-session-frames", 1, 10000000, &o.sessions.max_frames},
      {"--session-idle", 1, 86400 * 7, &idle},
      {"--reorder-wait-ms", 0, 600000, &reorder},
      {"--read-timeout", 1, 3600, &o.http_read_timeout_s},
      {"--max-sessions-per-client", 1, 1000000, &o.sessions.max_per_client},
      {"--rate-burst", 1, 1000000, &o.access.burst},
      {"--max-event-streams", 0, 1023, &o.max_event_streams},
  };
  for (const IntegerOption& i : integers) {
    Result<int> v = args.Integer(i.name, i.lo, i.hi);
    if (!v.ok()) return v.status();
    *i.out = *v;
  }
  Result<double> rate = args.Number("--rate-limit", 0, 1e6);
  if (!rate.ok()) return rate.status();
  o.access.rate_per_second = *rate;
  o.access.keys_file = args.Get("--api-keys-file");
  o.access.keys = args.Get("--api-keys");
  o.trust_forwarded_for = args.Has("--trust-forwarded-for");
  o.session_store = args.Get("--session-store");
  if (o.session_store != "memory") {
    Result<mocapnet::server::RedisAddress> store = mocapnet::server::ParseRedisUrl(o.session_store, args.Label("--session-store"));
    if (!store.ok()) return store.status();
  }
  o.max_body_bytes = static_cast<size_t>(max_body);
  o.max_request_bytes = static_cast<size_t>(max_request_bytes);
  o.max_unread_zmq_bytes = static_cast<size_t>(max_unread_zmq);
  if (o.max_request_bytes < o.max_body_bytes) {
    return Status::InvalidArgument("--max-request-bytes (" + std::to_string(max_request_bytes) +
                                   ") must be at least --max-body (" + std::to_string(max_body) + ")");
  }
  o.viewer = args.Get("--viewer");
  if (o.viewer != "on" && o.viewer != "off" && o.viewer != "auto") {
    return Status::InvalidArgument("--viewer: expected on, off or auto, got '" + o.viewer + "'");
  }
  o.viewer_dir = args.Get("--viewer-dir");
  o.sessions.idle_timeout = std::chrono::seconds(idle);
  o.reorder_wait = std::chrono::milliseconds(reorder);
  return o;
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
  Result<ServerOptions> options = ReadOptions(args);
  Result<mocapnet::server::LogLevel> level = mocapnet::server::ParseLogLevel(args.Get("--log-level"));
  for (const Status& s : {options.status(), level.status()}) {
    if (!s.ok()) {
      std::fprintf(stderr, "mocapnet-server: %s\n", s.message().c_str());
      return 2;
    }
  }
  mocapnet::server::Logger log(*level, args.Has("--log-json"));
  Result<int> drain = args.Integer("--drain-seconds", 0, 3600);
  if (!drain.ok()) {
    std::fprintf(stderr, "mocapnet-server: %s\n", drain.status().message().c_str());
    return 2;
  }

  // Signals go to this thread only (sigwait below), never to a serving thread.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);  // a client that hangs up mid-reply is not a reason to die

  Result<std::unique_ptr<mocapnet::server::Server>> server = mocapnet::server::Server::Start(*options, &log);
  if (!server.ok()) {
    log.Log(mocapnet::server::LogLevel::kError, "start_failed", {{"error", server.status().message()}});
    std::fprintf(stderr, "mocapnet-server: %s\n", server.status().message().c_str());
    return 1;
  }
  int signal_number = 0;
  sigwait(&stop_signals, &signal_number);
  log.Log(mocapnet::server::LogLevel::kInfo, "signal", {{"signal", signal_number == SIGINT ? "SIGINT" : "SIGTERM"}});
  if (*drain > 0) {
    (*server)->Drain();
    // A second signal ends the drain at once.
    timespec wait{*drain, 0};
    sigtimedwait(&stop_signals, nullptr, &wait);
  }
  (*server)->Stop();
  return 0;
}
