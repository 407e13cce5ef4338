// Service: the operations of the API, independent of the protocol.
//
// The HTTP and ZeroMQ fronts parse a request into JSON, call one of these
// operations and send its Reply back: the same validation, the same errors
// and the same results whichever protocol a client uses. Every error reply
// is {"error": {"code": ..., "message": ...}} with an HTTP status:
//   400 invalid_json, invalid_request, invalid_keypoints, unknown_lambda
//   404 unknown_session, not_found        410 session_expired
//   409 out_of_order, already_appended, session_conflict                      413 body_too_large, too_many_frames, session_full
//   401 unauthorized                       429 rate_limited, too_many_client_sessions
//   503 too_many_sessions, shutting_down, server_busy, too_many_connections,
//       too_many_streams, viewer_not_built, session_store_unavailable     500 internal
// and, from the HTTP framing (http_wire.h): 408 request_timeout, 411
// length_required, 414 uri_too_long, 417 expectation_failed, 431
// headers_too_large, 501 not_implemented, 505 http_version_not_supported.
// Sessions and one-shot conversions track the people of their frames
// (tracked_motion.h): "people": "main" (default) follows the main performer
// as `mocapnet convert` does; "all" gives every tracked person its own
// motion, named by its track id ("person").
// Motion rows are the canonical armature's 132 channels in the skeleton's
// channel order, rounded to the BVH writer's 4 decimals, so a row equals
// the same frame in the session's BVH file.
//
// Sessions live in memory (ServerOptions::session_store "memory"), or in a
// shared store (redis://...; redis_store.h) that every replica reads and
// writes: then the SessionStore here is a cache of the live state of
// sessions, brought up to date with the store's record before each use by
// replaying the frames other replicas committed (Sync), and an append is
// acknowledged only once its frames are committed. A store that cannot be
// reached gives 503 session_store_unavailable (Retry-After) and /readyz
// 503; nothing is applied half.
//
// Thread safety: every operation may be called from any number of threads.
#pragma once

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "access.h"
#include "batcher.h"
#include "budget.h"
#include "log.h"
#include "metrics.h"
#include "request.h"
#include "mocapnet/pose_model.h"
#include "mocapnet/server/server.h"
#include "redis_store.h"
#include "sessions.h"

namespace mocapnet::server {

using nlohmann::json;

class EventStream;

struct Reply {
  int status = 200;
  json body = json::object();  // the JSON reply, or metadata of a file reply
  // A JSON reply already written as text (the estimate reply, frame_reply.h):
  // when set, it is the reply (body stays empty, status < 400) and the fronts
  // send it as is, the ZeroMQ front with its "id" and "status" added.
  std::string text;
  std::string file;            // a file reply's contents (BVH, metrics text)
  std::string content_type;    // of `file`
  int retry_after_s = 0;       // > 0: the client should wait this long (429, 503)
  std::shared_ptr<EventStream> stream;  // a live event stream to send (HTTP only; OpenEvents)
  std::string error_code() const;  // body.error.code, or "" for a success
};

Reply ErrorReply(int status, const std::string& code, const std::string& message);

inline constexpr const char* kBvhContentType = "application/x-bvh";

// A live subscription to one session's frames (GET /v1/sessions/{id}/events):
// `hello()` is its first event (the session as it stands), then the
// subscriber's batches. It holds one of ServerOptions::max_event_streams
// (each stream holds an HTTP thread for as long as it is open) until
// destroyed. Thread safety: used by one writer thread.
class EventStream {
 public:
  EventStream(std::shared_ptr<Session> session, std::atomic<int>* open_streams, json hello);
  ~EventStream();
  EventStream(const EventStream&) = delete;
  EventStream& operator=(const EventStream&) = delete;

  EventSubscriber& subscriber() { return *subscriber_; }
  const json& hello() const { return hello_; }

 private:
  const std::shared_ptr<Session> session_;
  const std::shared_ptr<EventSubscriber> subscriber_;
  std::atomic<int>* const open_streams_;
  const json hello_;
};

class Service {
 public:
  // `limits` (models_dir/channel-limits.json) enable the "refine" field;
  // without them a request that asks for refinement is refused.
  Service(std::vector<std::shared_ptr<const PoseModel>> models, AccessControl access, const ServerOptions& options,
          Metrics* metrics, Logger* log, std::optional<ChannelLimits> limits = std::nullopt);

  // Access control before any operation but the probes: the API key the
  // request presented ("" if none) and the peer's address. Sets `client` (the
  // name per-client limits use) or returns the 401 / 429 refusal.
  std::optional<Reply> Admit(const std::string& key, const std::string& address, std::string* client);

  // A request document (HTTP body, ZeroMQ message) parsed within the
  // limits, checked as it is read: nesting (400 invalid_json), more than
  // max_frames_per_request "frames" (413 too_many_frames), memory
  // (kJsonAmplification, budget.h). `source` names it in errors ("request body").
  std::optional<Reply> ParseRequest(std::string_view text, const std::string& source, json* out) const;

  Reply Health() const;
  Reply Ready() const;
  Reply MetricsText() const;
  Reply Models() const;
  Reply Skeleton() const;
  Reply Estimate(const json& request);
  // The same without blocking: `done` gets the reply, on a compute worker
  // once the frames are estimated (or on this thread, when the request is
  // refused or batching is off). Requests are read and checked before this
  // returns: `request` need not outlive the call. A `sink` is flushed after
  // `done`, once per batch (BatchingEstimator::Submit).
  void StartEstimate(const json& request, std::function<void(Reply)> done, CompletionSink* sink = nullptr);
  // Every model's batches held while the caller submits several estimates
  // (BatchingEstimator::Hold).
  std::vector<BatchingEstimator::Hold> HoldBatches();
  // Frames in, the complete BVH of them out (one request, no session); with
  // "people": "all" a JSON reply holding every person's BVH.
  Reply Convert(const json& request);
  // `client` is Admit's name. With API keys, a session belongs to the key
  // that opened it: for any other key it is unknown (404 unknown_session).
  Reply OpenSession(const json& request, const std::string& client = "");
  Reply AppendFrames(const std::string& id, const json& request, const std::string& client = "");
  // `query` may hold "person" (a track id; "all" sessions only: one
  // person's BVH).
  Reply SessionBvh(const std::string& id, const json& query, const std::string& client = "");
  // The session's tracks: person id, first and last frame, frame counts.
  Reply SessionPeople(const std::string& id, const std::string& client = "");
  Reply CloseSession(const std::string& id, const std::string& client = "");
  // The open sessions `client` opened (sessions belong to their owner:
  // without API keys, the client's address), oldest first.
  Reply ListSessions(const std::string& client = "");
  // A reply whose `stream` follows the session's frames as they are
  // estimated; or the refusal (unknown session as every route; 503
  // too_many_streams with max_event_streams open).
  Reply OpenEvents(const std::string& id, const std::string& client = "");

  // Closes idle sessions (called periodically by the server).
  void ExpireIdleSessions();
  // From now on Ready() says 503 and new sessions are refused.
  void BeginShutdown() { shutting_down_ = true; }

  const ServerOptions& options() const { return options_; }
  // The bytes of requests held at once (budget.h), shared by both fronts.
  ByteBudget& request_bytes() { return request_bytes_; }

 private:
  struct Engine {
    std::shared_ptr<const PoseModel> model;
    std::unique_ptr<BatchingEstimator> batcher;
    std::vector<std::string> class_names;  // the model's, by class index (frame_reply.h)
  };

  // A stateless request's frames, estimated.
  struct StatelessFrames {
    Engine* engine = nullptr;
    double lambda = 0;
    DetectionFrames frames;
    Camera camera;
    double parse_ms = 0;
  };

  struct PendingEstimate;
  // Reads and checks an estimate request; or the refusal.
  std::optional<Reply> ReadEstimate(const json& request, PendingEstimate* out);
  // The reply of an estimate whose frames are estimated.
  static Reply EstimateReply(PendingEstimate& pending);

  // The engine a request asks for ("lambda", default the default lambda).
  Result<Engine*> EngineFor(const json& request, double* lambda);
  // The same, or the refusal (unknown lambda, not a number).
  std::optional<Reply> FindEngine(const json& request, Engine** engine, double* lambda);
  // Validates and reads an estimate / convert request; or the refusal.
  std::optional<Reply> ReadStateless(const json& request, StatelessFrames* out);
  // Tracks and estimates frames as the next frames of `motion` (hysteresis,
  // filter, refinement) and appends them; returns the per-frame results of
  // the reply ("frames").
  static json AppendToMotion(const Engine& engine, const DetectionFrames& frames, TrackedMotion* motion);
  // The person-frames `frames` would add to `motion` beyond `limit`; or the refusal.
  static std::optional<Reply> CheckPersonFrames(const TrackedMotion& motion, const DetectionFrames& frames, int limit,
                                                const std::string& what);
  // The refiner of a request's "refine" field (null when off), or the refusal.
  std::optional<Reply> FindRefiner(const json& request, RefineOptions* options,
                                   std::shared_ptr<const Refiner>* refiner) const;
  // The request's frames, unparsed; or the refusal (missing, too many).
  std::optional<Reply> ReadFrameValues(const json& request, std::vector<const json*>* values) const;
  Result<std::shared_ptr<Session>> FindSession(const std::string& id, const std::string& client, Reply* error);
  Reply AppendLocked(Session& session, const Engine& engine, const DetectionFrames& frames, int first_frame)
      EXCLUDES(session.mutex);
  // The appended frames' results (AppendToMotion's) to the session's event
  // subscribers, one event per frame numbered from `first`; session.mutex held.
  static void PublishFrames(Session& session, int first, const json& frames) REQUIRES(session.mutex);
  // The session's limits before an append of `frames` at `first_frame` (lock held); or the refusal.
  std::optional<Reply> CheckAppend(const Session& session, const DetectionFrames& frames, int first_frame) const
      REQUIRES(session.mutex);

  // The settings of an open request, or of a stored session (SettingsJson),
  // validated, with the session's empty motion; or the refusal.
  std::optional<Reply> ReadSessionSettings(const json& request, SessionSettings* settings, Engine** engine,
                                           std::optional<TrackedMotion>* motion);
  // What the shared store records of the settings: read back by ReadSessionSettings.
  static json SettingsJson(const SessionSettings& settings);
  std::string OwnerFilter(const std::string& client) const { return access_.keys_required() ? client : ""; }

  // Shared store only. The cached session, or the store's record loaded into
  // the cache (its motion empty until Sync); or the refusal.
  std::shared_ptr<Session> FindShared(const std::string& id, const std::string& client, Reply* error);
  // What Sync and the append commit may find: done, or the cached state was
  // dropped (another replica won a race; look the session up again).
  enum class Step { kDone, kAgain };
  // Lock held: refreshes the TTL and replays the frames the store holds
  // beyond the cached state. *error is set when it fails.
  Step Sync(Session& session, std::optional<Reply>* error) REQUIRES(session.mutex);
  // Lock held: removes the session from the cache (its state is not the store's).
  void DropCached(Session& session) REQUIRES(session.mutex);
  // The session, found (memory) or found and synced (shared store), with
  // `lock` held on its mutex (the caller tells the analysis: mutex.AssertHeld()); or null and *error.
  std::shared_ptr<Session> Acquire(const std::string& id, const std::string& client,
                                   std::unique_lock<Mutex>* lock, Reply* error);
  Reply AppendShared(const std::string& id, const std::string& client, const Engine& engine,
                     const DetectionFrames& frames, int first_frame);
  // Lock held: waits (polling the store) until the session's next frame is first_frame.
  Step WaitForTurnShared(Session& session, int first_frame, std::optional<Reply>* error) REQUIRES(session.mutex);
  // Lock held: appends and commits; kAgain if the commit lost a race.
  Step CommitAppend(Session& session, const Engine& engine, const DetectionFrames& frames, Reply* reply)
      REQUIRES(session.mutex);
  Reply CloseShared(const std::string& id, const std::string& client);

  const ServerOptions options_;
  Metrics* const metrics_;
  Logger* const log_;
  AccessControl access_;
  std::map<double, Engine> engines_;
  double default_lambda_ = 1.0;
  std::optional<ChannelLimits> limits_;
  std::unique_ptr<RedisSessionStore> shared_;  // null: sessions live in memory (sessions_)
  SessionStore sessions_;                      // the sessions, or (shared_) the cache of their live state
  std::atomic<bool> shutting_down_{false};
  ByteBudget request_bytes_;
  std::atomic<int> open_streams_{0};  // EventStreams alive
};

}  // namespace mocapnet::server
