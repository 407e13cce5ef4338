// Remote conversion and live streaming of keypoint frames into a server
// session, returning the complete BVH the server assembles.
//
// ConvertRemotely sends every frame as fast as the server takes them:
// numbered appends of `frames_per_request` frames, `depth` of them in
// flight, then fetches the session's BVH and closes the session. Its result
// equals byte for byte what `mocapnet convert` writes for the same frames
// with the server's model.
//
// StreamRemotely plays the frames as a capture machine would: frame i is
// sent at start + i / fps as its own numbered append, whether or not the
// earlier ones were answered. It stops early when `stop` says so (e.g.
// Ctrl-C), and then or at the end waits for the replies in flight and
// fetches the BVH of every frame sent. When an append fails (the server is
// lost, or refuses) it stops sending, and if the BVH can no longer be
// fetched, assembles the frames answered so far itself
// (AssembleAnswered); StreamOutcome says which.
//
// Thread safety: each call is independent; the callbacks run on the
// calling thread.
#pragma once

#include <functional>
#include <span>
#include <string>

#include "mocapnet/client/connection.h"
#include "mocapnet/client/session.h"

namespace mocapnet::client {

struct ConvertOptions {
  SessionSettings session;
  int frames_per_request = 64;
  int depth = 4;  // appends in flight
  std::function<void(int answered, int total)> progress;  // after every reply
};

Result<std::string> ConvertRemotely(const Endpoint& endpoint, const ClientOptions& client,
                                    std::span<const SentFrame> frames, const ConvertOptions& options);

struct StreamProgress {
  int sent = 0, answered = 0, total = 0;
  double seconds = 0;            // since the first frame was sent
  double last_latency_ms = 0;    // of the latest reply
};

struct StreamOptions {
  SessionSettings session;  // session.fps is also the playback rate
  int depth = 8;            // appends in flight at most before frames queue
  std::function<bool()> stop;                            // polled between frames
  std::function<void(const StreamProgress&)> progress;   // after every reply
};

struct StreamOutcome {
  std::string bvh;             // the complete BVH of the frames kept
  int sent = 0, answered = 0;  // frames
  int kept = 0;                // frames in `bvh`
  bool stopped = false;        // `stop` ended the stream early
  bool assembled_locally = false;  // the server's BVH could not be fetched
  Status failure;              // the append or fetch failure that ended the stream, if any
  std::vector<double> latencies_ms;  // per answered frame, Submit() to reply
  double seconds = 0;          // sending and answering
};

// Errors: the session cannot be opened (then nothing was sent).
Result<StreamOutcome> StreamRemotely(const Endpoint& endpoint, const ClientOptions& client,
                                     std::span<const SentFrame> frames, const StreamOptions& options);

}  // namespace mocapnet::client
