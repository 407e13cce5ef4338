#include "cli.h"

#include "input_options.h"

#include <unistd.h>

#include <cstdio>

#include "mocapnet/camera.h"
#include "mocapnet/keypoints.h"
#include "mocapnet/pose_model.h"
#include "mocapnet/temporal.h"

namespace mocapnet::client::cli {

int Fail(const std::string& command, const Status& status, int code) {
  std::fprintf(stderr, "mocapnet-client %s: %s\n", command.c_str(), status.message().c_str());
  return code;
}

int ParseOrExit(const std::string& command, tools::Args* args, const std::vector<std::string>& argv) {
  return args->ParseOrExit("mocapnet-client " + command, argv);
}

void AddServerOptions(tools::Args* args, const std::string& default_server, int default_retries) {
  const ClientOptions d;
  args->Option("--server", 1, default_server, "http://HOST:PORT (HTTP) or tcp://HOST:PORT (ZeroMQ)")
      .Option("--timeout-ms", 1, std::to_string(d.timeout.count()), "how long to wait for each reply")
      .Option("--connect-timeout-ms", 1, std::to_string(d.connect_timeout.count()),
              "how long to wait for a connection to the server")
      .Option("--retries", 1, std::to_string(default_retries),
              "extra attempts for a request that failed harmlessly (see client/README.md)")
      .Option("--retry-backoff-ms", 1, std::to_string(d.retry_backoff.count()),
              "wait before the first retry; doubled for each further one");
  args->FromEnv("--server", "MOCAPNET_SERVER");
}

Result<ClientOptions> ReadClientOptions(const tools::Args& args) {
  Result<int> timeout = args.Integer("--timeout-ms", 1, 3600000);
  Result<int> connect = args.Integer("--connect-timeout-ms", 1, 600000);
  Result<int> retries = args.Integer("--retries", 0, 100);
  Result<int> backoff = args.Integer("--retry-backoff-ms", 0, 600000);
  for (const Status& s : {timeout.status(), connect.status(), retries.status(), backoff.status()}) {
    if (!s.ok()) return s;
  }
  ClientOptions o;
  o.timeout = std::chrono::milliseconds(*timeout);
  o.connect_timeout = std::chrono::milliseconds(*connect);
  o.retries = *retries;
  o.retry_backoff = std::chrono::milliseconds(*backoff);
  return o;
}

Result<Endpoint> ReadEndpoint(const tools::Args& args, const std::string& protocol) {
  if (!protocol.empty() && protocol != "http" && protocol != "zmq") {
    return Status::InvalidArgument("--protocol must be http or zmq, got '" + protocol + "'");
  }
  std::string url = args.Get("--server");
  if (url.find("://") == std::string::npos && !protocol.empty()) url = (protocol == "http" ? "http://" : "tcp://") + url;
  Result<Endpoint> e = ParseEndpoint(url);
  if (!e.ok()) return e.status().WithContext("--server");
  if (!protocol.empty() && protocol != ProtocolName(e->protocol)) {
    return Status::InvalidArgument("--server " + url + " is " + ProtocolName(e->protocol) + ", but --protocol is " + protocol);
  }
  return e;
}

void AddInputOptions(tools::Args* args, bool required) {
  args->Option("--from", 1, "",
               std::string("OpenPose JSON file or folder, MMPose predictions JSON, or MocapNET CSV") +
                   (required ? "" : " (default: generated frames of a procedural walk)"))
      .Option("--size", 2, required ? "" : "1920 1080", "frame width and height in pixels of the video")
      .Option("--threshold", 1, tools::NumberText(keypoints::kDefaultConfidenceThreshold),
              "keypoint confidence below which a point counts as not visible");
  tools::AddCoordinatesOption(args);
  tools::AddCameraOptions(args, true);
}

Result<FrameSource> ReadFrameSource(const tools::Args& args) {
  if (!args.Has("--size") && args.Get("--size").empty()) return Status::InvalidArgument("--size W H is required");
  Result<int> width = args.Integer("--size", 1, kMaxFrameSide, 0), height = args.Integer("--size", 1, kMaxFrameSide, 1);
  Result<double> threshold = args.Number("--threshold", keypoints::kMinConfidenceThreshold, 1.0);
  Result<Coordinates> coordinates = tools::ReadCoordinatesOption(args);
  for (const Status& s : {width.status(), height.status(), threshold.status(), coordinates.status()}) {
    if (!s.ok()) return s;
  }
  Result<Camera> camera = tools::ReadCameraOptions(args, *width, *height);
  if (!camera.ok()) return camera.status();
  return FrameSource{args.Get("--from"), *width, *height, static_cast<float>(*threshold), *coordinates, *camera};
}

Result<std::optional<double>> ReadLambda(const tools::Args& args) {
  if (!args.Has("--lambda")) return std::optional<double>();
  Result<double> lambda = args.Number("--lambda", kMinLambda, kMaxLambda);
  if (!lambda.ok()) return lambda.status();
  return std::optional<double>(*lambda);
}

void AddSessionJobOptions(tools::Args* args, const SessionJobDefaults& d) {
  AddServerOptions(args, d.server, ClientOptions().retries);
  AddInputOptions(args, true);
  args->Option("--lambda", 1, "", "model to use (default: the server's default model)")
      .Option("--fps", 1, d.fps, d.fps_help)
      .Option("--depth", 1, d.depth, d.depth_help)
      .Option("--filter", 1, d.filter, "temporal filter of the session: off, causal (live One Euro) or offline\n"
              "                          (the whole sequence smoothed when the BVH is fetched)")
      .Option("--refine", 1, d.refine, "fit the networks' pose to the 2D keypoints on the server: on or off")
      .Option("--refine-iterations", 1, "", "with --refine on: iterations at most (default: the server's)")
      .Option("--floor", 1, d.floor, "the motion upright on its floor, planted feet locked (mocapnet/floor.h): on or off")
      .Option("--proportions", 1, d.proportions, "with --refine on: the performer's segment lengths for the refinement\n"
              "                          (the BVH stays on the canonical armature): off, auto (estimated by the server from\n"
              "                          the whole sequence, for the complete BVH) or a list such as thigh=1.1,shin=1.05")
      .Option("-o", 1, "", "output BVH file (written atomically)")
      .Option("--quiet", 0, "", "no progress line and no summary");
}

Result<SessionJob> ReadSessionJob(const tools::Args& args) {
  const bool needs_fps = args.Get("--fps").empty();
  if (!args.Has("--from") || !args.Has("--size") || !args.Has("-o") || needs_fps) {
    return Status::InvalidArgument(std::string("--from, --size") + (needs_fps ? ", --fps" : "") + " and -o are required");
  }
  Result<FrameSource> source = ReadFrameSource(args);
  Result<Endpoint> endpoint = ReadEndpoint(args);
  Result<ClientOptions> client = ReadClientOptions(args);
  Result<std::optional<double>> lambda = ReadLambda(args);
  Result<double> fps = args.Number("--fps", kMinFps, kMaxFps);
  Result<int> depth = args.Integer("--depth", 1, 256);
  for (const Status& s :
       {source.status(), endpoint.status(), client.status(), lambda.status(), fps.status(), depth.status()}) {
    if (!s.ok()) return s;
  }
  Result<std::vector<SentFrame>> frames = ReadFramesToSend(*source);
  if (!frames.ok()) return frames.status();
  const std::string filter = args.Get("--filter");
  if (filter != "off" && filter != "causal" && filter != "offline") {
    return Status::InvalidArgument("--filter: expected off, causal or offline, got '" + filter + "'");
  }
  const std::string refine = args.Get("--refine");
  if (refine != "on" && refine != "off") {
    return Status::InvalidArgument("--refine: expected on or off, got '" + refine + "'");
  }
  const std::string floor = args.Get("--floor");
  if (floor != "on" && floor != "off") return Status::InvalidArgument("--floor: expected on or off, got '" + floor + "'");
  Result<int> iterations = args.Has("--refine-iterations") ? args.Integer("--refine-iterations", 1, 100) : Result<int>(0);
  if (!iterations.ok()) return iterations.status();
  SessionJob job{*endpoint, *client,
                 {.width = source->width, .height = source->height, .fps = *fps, .lambda = *lambda, .filter = filter,
                  .camera = source->camera, .refine = refine == "on", .refine_iterations = *iterations, .floor = floor == "on"},
                 std::move(*frames), *depth, args.Get("-o")};
  if (args.Has("--threshold")) job.session.threshold = source->threshold;
  const std::string proportions = args.Get("--proportions");
  if (proportions == "auto") {
    job.session.estimate_proportions = true;
  } else if (proportions != "off") {
    Result<BodyProportions> given = ParseBodyProportions(proportions);
    if (!given.ok()) return given.status().WithContext("--proportions");
    job.session.proportions = *given;
  }
  if (refine != "on") {
    // Only the refinement uses them: the default is quietly off, an explicit value is refused.
    if (args.Has("--proportions") && proportions != "off") {
      return Status::InvalidArgument("--proportions " + proportions.substr(0, 80) + " changes only the refinement: it needs --refine on");
    }
    job.session.estimate_proportions = false;
    job.session.proportions.reset();
  }
  return job;
}

bool ShowsProgress(const tools::Args& args) { return !args.Has("--quiet") && isatty(STDERR_FILENO); }

}  // namespace mocapnet::client::cli
