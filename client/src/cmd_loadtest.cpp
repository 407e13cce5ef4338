// mocapnet-client loadtest: throughput and latency of a server under load.
#include <cstdio>

#include "cli.h"
#include "mocapnet/client/loadtest.h"

namespace mocapnet::client::cli {

namespace {

constexpr int kGeneratedFrames = 256;

Status ReadBounds(const tools::Args& args, LoadTestOptions* o) {
  if (!args.Has("--requests") && !args.Has("--duration")) {
    return Status::InvalidArgument("give --requests N or --duration S (or both: whichever comes first)");
  }
  if (args.Has("--requests")) {
    Result<int> n = args.Integer("--requests", 1, 1000000000);
    if (!n.ok()) return n.status();
    o->requests = *n;
  }
  if (args.Has("--duration")) {
    Result<double> s = args.Number("--duration", 0.001, 86400);
    if (!s.ok()) return s.status();
    o->duration = std::chrono::milliseconds(static_cast<long>(*s * 1000));
  }
  return Status::Ok();
}

Status ReadFrames(const tools::Args& args, LoadTestOptions* o) {
  Result<FrameSource> source = ReadFrameSource(args);
  if (!source.ok()) return source.status();
  o->width = source->width;
  o->height = source->height;
  if (args.Has("--fov") || args.Has("--focal")) o->camera = source->camera;
  if (!args.Has("--from")) {
    o->frames = GeneratedWalkFrames(kGeneratedFrames, o->width, o->height);
    return o->frames.empty() ? Status::InvalidArgument("--size: the walk does not fit a frame that small") : Status::Ok();
  }
  Result<std::vector<SentFrame>> frames = ReadFramesToSend(*source);
  if (!frames.ok()) return frames.status();
  o->frames = std::move(*frames);
  return Status::Ok();
}

}  // namespace

int RunLoadTest(const std::vector<std::string>& argv) {
  tools::Args args("mocapnet-client loadtest --server URL --concurrency C (--requests N | --duration S) [options]",
                   "Loads a mocapnet-server with C workers, each on its own connection (HTTP keep-alive or a\n"
                   "ZeroMQ DEALER), sending requests back to back, and reports throughput, latency percentiles\n"
                   "and errors by kind. Exits 1 if any request failed.");
  AddServerOptions(&args, "http://127.0.0.1:8080", 0);
  AddInputOptions(&args, false);
  args.Option("--protocol", 1, "", "http or zmq (default: from the --server scheme; a HOST:PORT without one takes it)")
      .Option("--concurrency", 1, "1", "workers, each with its own connection")
      .Option("--requests", 1, "", "stop after this many requests")
      .Option("--duration", 1, "", "stop after this many seconds")
      .Option("--frames-per-request", 1, "1", "frames in each request")
      .Option("--lambda", 1, "", "model to use (default: the server's default model)")
      .Option("--sessions", 0, "", "numbered appends to one session per worker instead of estimates")
      .Option("--json", 0, "", "print the report as one JSON object")
      .Option("--print-body", 0, "", "print the body of the first estimate request and exit (for wrk)");
  if (int code = ParseOrExit("loadtest", &args, argv); code >= 0) return code;
  LoadTestOptions o;
  Result<Endpoint> endpoint = ReadEndpoint(args, args.Get("--protocol"));
  Result<ClientOptions> client = ReadClientOptions(args);
  Result<std::optional<double>> lambda = ReadLambda(args);
  Result<int> concurrency = args.Integer("--concurrency", 1, 4096);
  Result<int> per = args.Integer("--frames-per-request", 1, 100000);
  const bool print_body = args.Has("--print-body");
  for (const Status& s : {endpoint.status(), client.status(), lambda.status(), concurrency.status(), per.status(),
                          print_body ? Status::Ok() : ReadBounds(args, &o), ReadFrames(args, &o)}) {
    if (!s.ok()) return Fail("loadtest", s);
  }
  o.endpoint = *endpoint;
  o.client = *client;
  o.lambda = *lambda;
  o.concurrency = *concurrency;
  o.frames_per_request = *per;
  o.sessions = args.Has("--sessions");
  if (print_body) {
    std::printf("%s\n", FirstEstimateBody(o).c_str());
    return 0;
  }
  Result<LoadTestReport> report = RunLoadTest(o);
  if (!report.ok()) return Fail("loadtest", report.status());
  if (args.Has("--json")) {
    std::printf("%s\n", ReportJson(o, *report).dump().c_str());
  } else {
    std::fputs(FormatReport(o, *report).c_str(), stdout);
  }
  return report->succeeded == report->requests ? 0 : 1;
}

}  // namespace mocapnet::client::cli
