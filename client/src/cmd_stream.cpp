// mocapnet-client stream: plays keypoint frames into a server session in
// real time, as a capture machine would, and saves the complete BVH.
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>

#include "cli.h"
#include "mocapnet/client/loadtest.h"
#include "mocapnet/client/remote.h"

namespace mocapnet::client::cli {

namespace {

// The handler may run on any thread (the client's workers do not block the
// signals), so the flag is an atomic rather than a volatile sig_atomic_t.
std::atomic<int> stop_signal = 0;
static_assert(std::atomic<int>::is_always_lock_free, "a signal handler may only touch lock-free atomics");

void OnStopSignal(int signal_number) { stop_signal = signal_number; }

void CatchStopSignals() {
  struct sigaction action = {};
  action.sa_handler = OnStopSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

// The live line: frames sent and answered, the sending rate, the latency.
class LiveLine {
 public:
  void operator()(const StreamProgress& p) {
    const auto now = std::chrono::steady_clock::now();
    if (now - shown_ < std::chrono::milliseconds(250) && p.answered < p.total) return;
    shown_ = now;
    std::fprintf(stderr, "\rsent %d/%d  answered %d  %.1f frames/s  latency %.1f ms   ", p.sent, p.total, p.answered,
                 p.seconds > 0 ? p.sent / p.seconds : 0.0, p.last_latency_ms);
    std::fflush(stderr);
  }

 private:
  std::chrono::steady_clock::time_point shown_;
};

void PrintSummary(const std::string& out, StreamOutcome& o) {
  LatencySummary l = Summarize(o.latencies_ms);
  std::printf("%s: %d frames (+ T-pose); %d sent, %d answered in %.2f s (%.1f frames/s); "
              "latency ms p50 %.2f p90 %.2f p99 %.2f max %.2f\n",
              out.c_str(), o.kept, o.sent, o.answered, o.seconds, o.seconds > 0 ? o.sent / o.seconds : 0.0, l.p50,
              l.p90, l.p99, l.max);
  std::fflush(stdout);  // before an error line on stderr
}

}  // namespace

int RunStream(const std::vector<std::string>& argv) {
  tools::Args args("mocapnet-client stream --server ENDPOINT --from PATH --size W H --fps F -o OUT.bvh [options]",
                   "Plays 2D keypoint frames at --fps into a streaming session, one numbered append per frame,\n"
                   "without waiting for earlier replies, and shows the live rate and latency. At the end, or on\n"
                   "SIGINT/SIGTERM for the frames sent so far, it saves the session's complete BVH. If the server\n"
                   "is lost, it writes the frames answered until then, assembled from the rows it received, and\n"
                   "exits with 3.");
  AddSessionJobOptions(&args, {"tcp://127.0.0.1:5555", "", "frames per second to send (also the BVH's frame rate)",
                               "8", "appends in flight at once; later frames queue", "causal", "off", "off", "off"});
  if (int code = ParseOrExit("stream", &args, argv); code >= 0) return code;
  Result<SessionJob> job = ReadSessionJob(args);
  if (!job.ok()) return Fail("stream", job.status());

  StreamOptions options;
  options.session = job->session;
  options.depth = job->depth;
  options.stop = [] { return stop_signal != 0; };
  const bool live = ShowsProgress(args);
  if (live) options.progress = LiveLine();
  CatchStopSignals();
  Result<StreamOutcome> outcome = StreamRemotely(job->endpoint, job->client, job->frames, options);
  if (live) std::fputc('\n', stderr);
  if (!outcome.ok()) return Fail("stream", outcome.status());
  const std::string& out = job->out;
  if (outcome->kept == 0) {
    return Fail("stream", Status::Unavailable("no frame was answered, nothing written (" +
                                              outcome->failure.message() + ")"));
  }
  if (Status s = WriteFileAtomically(out, outcome->bvh); !s.ok()) return Fail("stream", s);
  if (!args.Has("--quiet")) PrintSummary(out, *outcome);
  if (outcome->assembled_locally) {
    return Fail("stream",
                Status::Unavailable("lost the server: " + outcome->failure.message() + "; wrote the " +
                                    std::to_string(outcome->kept) + " frames answered before, assembled locally, to " + out),
                kExitLostServer);
  }
  if (!outcome->failure.ok()) {
    return Fail("stream", Status::Unavailable("the stream ended early: " + outcome->failure.message() + "; wrote the " +
                                              std::to_string(outcome->kept) + " frames the server holds to " + out));
  }
  if (outcome->stopped && !args.Has("--quiet")) {
    std::printf("stopped by %s after %d of %zu frames\n", stop_signal == SIGINT ? "SIGINT" : "SIGTERM",
                outcome->sent, job->frames.size());
  }
  return 0;
}

}  // namespace mocapnet::client::cli
