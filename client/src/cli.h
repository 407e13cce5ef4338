// mocapnet-client's subcommands and the options they share.
//
// Exit codes: 0 done, 1 failure (the server is down, slow or refused; bad
// input), 2 usage error, 3 (stream) the server was lost and the BVH was
// assembled from the rows received.
#pragma once

#include <string>
#include <vector>

#include "args.h"
#include "mocapnet/client/connection.h"
#include "mocapnet/client/session.h"

namespace mocapnet::client::cli {

inline constexpr int kExitLostServer = 3;

int RunConvert(const std::vector<std::string>& argv);
int RunStream(const std::vector<std::string>& argv);
int RunLoadTest(const std::vector<std::string>& argv);

// Prints "mocapnet-client <command>: <message>" and returns `code`.
int Fail(const std::string& command, const Status& status, int code = 1);
// Parses argv; returns -1 to continue, else the exit code (help: 0, error: 2).
int ParseOrExit(const std::string& command, tools::Args* args, const std::vector<std::string>& argv);

// --server URL, --timeout-ms, --connect-timeout-ms, --retries, --retry-backoff-ms.
void AddServerOptions(tools::Args* args, const std::string& default_server, int default_retries);
Result<ClientOptions> ReadClientOptions(const tools::Args& args);
// --server as given, with the scheme of `protocol` ("http", "zmq" or "") added when it has none.
Result<Endpoint> ReadEndpoint(const tools::Args& args, const std::string& protocol = "");

// --from, --size W H, --threshold.
void AddInputOptions(tools::Args* args, bool required);
Result<FrameSource> ReadFrameSource(const tools::Args& args);
// --lambda L (the server's default when absent).
Result<std::optional<double>> ReadLambda(const tools::Args& args);

// What convert and stream both take: a server, the frames of an input, the
// session to send them into, the output file.
struct SessionJob {
  Endpoint endpoint;
  ClientOptions client;
  SessionSettings session;
  std::vector<SentFrame> frames;
  int depth = 1;
  std::string out;
};
struct SessionJobDefaults {
  const char* server;
  const char* fps;  // "" when --fps is required
  const char* fps_help;
  const char* depth;
  const char* depth_help;
  const char* filter;  // the temporal filter the session asks for (mocapnet/temporal.h)
  const char* refine;  // whether the session asks for refinement (mocapnet/refine.h): "on" or "off"
  const char* floor;   // whether the session's motion stands on its floor (mocapnet/floor.h): "on" or "off"
  const char* proportions;  // the refinement's segment lengths (mocapnet/proportions.h): "off", "auto" or a list
};
// The server, input, --lambda, --fps, --depth, -o and --quiet options.
void AddSessionJobOptions(tools::Args* args, const SessionJobDefaults& defaults);
// Reads and checks them, then the input's frames.
Result<SessionJob> ReadSessionJob(const tools::Args& args);

// Whether progress lines go to the terminal (stderr is one, no --quiet).
bool ShowsProgress(const tools::Args& args);

}  // namespace mocapnet::client::cli
