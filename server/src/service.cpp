#include "service.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "mocapnet/armature.h"
#include "mocapnet/bvh.h"
#include "mocapnet/floor.h"
#include "mocapnet/keypoint_json.h"
#include "frame_reply.h"

namespace mocapnet::server {

namespace {

// "floor" in /v1/bvh and session requests when absent: off, so a request
// gets the camera-frame motion it always got; clients ask for the floor
// (mocapnet-client sends `mocapnet convert`'s default, README.md "Floor").
constexpr bool kDefaultFloor = false;

using Seconds = std::chrono::duration<double>;

double Milliseconds(Clock::time_point since) { return Seconds(Clock::now() - since).count() * 1e3; }

Reply JsonReply(int status, json body) {
  Reply r;
  r.status = status;
  r.body = std::move(body);
  return r;
}

Reply ShuttingDown() {
  Reply r = ErrorReply(503, "shutting_down", "the server is shutting down");
  r.retry_after_s = 1;
  return r;
}

Reply BadRequest(const std::string& code, const Status& status) { return ErrorReply(400, code, status.message()); }

Reply StoreUnavailable(const Status& status) {
  Reply r = ErrorReply(503, "session_store_unavailable", status.message());
  r.retry_after_s = 1;
  return r;
}

// The shared store of options.session_store, or null for "memory" (Server::Start checked the URL).
std::unique_ptr<RedisSessionStore> MakeSharedStore(const ServerOptions& options, Metrics* metrics) {
  if (options.session_store == "memory") return nullptr;
  Result<RedisAddress> address = ParseRedisUrl(options.session_store);
  if (!address.ok()) return nullptr;
  const StoreLimits limits{options.sessions.idle_timeout, options.sessions.max_sessions,
                           options.sessions.max_per_client};
  return std::make_unique<RedisSessionStore>(*address, limits, metrics);
}

// How many times a shared-store request looks its session up again after
// losing a race to another replica before it gives up (409 conflict).
constexpr int kSharedAttempts = 4;
// How often an append waiting for its turn asks the store whether another
// replica appended the frames before it.
constexpr std::chrono::milliseconds kTurnPoll{10};

}  // namespace

std::string Reply::error_code() const {
  const auto e = body.find("error");
  if (e == body.end() || !e->is_object() || !e->contains("code")) return "";
  return (*e)["code"].get<std::string>();
}

EventStream::EventStream(std::shared_ptr<Session> session, std::atomic<int>* open_streams, json hello)
    : session_(std::move(session)), subscriber_(session_->events.Subscribe()), open_streams_(open_streams),
      hello_(std::move(hello)) {}

EventStream::~EventStream() {
  session_->events.Unsubscribe(subscriber_.get());
  --*open_streams_;
}

Reply ErrorReply(int status, const std::string& code, const std::string& message) {
  Reply r;
  r.status = status;
  r.body = {{"error", {{"code", code}, {"message", message}}}};
  return r;
}

Service::Service(std::vector<std::shared_ptr<const PoseModel>> models, AccessControl access,
                 const ServerOptions& options, Metrics* metrics, Logger* log, std::optional<ChannelLimits> limits)
    : options_(options), metrics_(metrics), log_(log), access_(std::move(access)), limits_(std::move(limits)),
      shared_(MakeSharedStore(options, metrics)),
      sessions_(options.sessions, shared_ ? SessionStore::Role::kCache : SessionStore::Role::kStore),
      request_bytes_(std::max(options.max_request_bytes, options.max_body_bytes)) {
  for (auto& model : models) {
    const double lambda = model->lambda();
    auto batcher = std::make_unique<BatchingEstimator>(
        model, options.batching, [metrics, lambda](int frames) { metrics->CountBatch(lambda, frames); });
    std::vector<std::string> names;
    for (const PoseClass& c : model->classes()) names.push_back(c.name);
    engines_[lambda] = Engine{std::move(model), std::move(batcher), std::move(names)};
  }
  // lambda 1.0 (the paper's choice and the more accurate model) when loaded.
  default_lambda_ = engines_.count(kDefaultLambda) ? kDefaultLambda : engines_.begin()->first;
}

std::optional<Reply> Service::Admit(const std::string& key, const std::string& address, std::string* client) {
  Result<std::string> name = access_.Authenticate(key, address);
  if (!name.ok()) return ErrorReply(401, "unauthorized", name.status().message());
  if (const int wait = access_.Admit(*name); wait > 0) {
    Reply r = ErrorReply(429, "rate_limited", "too many requests from " + *name + "; retry in " +
                                                  std::to_string(wait) + " s");
    r.retry_after_s = wait;
    return r;
  }
  *client = *name;
  return std::nullopt;
}

std::optional<Reply> Service::ParseRequest(std::string_view text, const std::string& source, json* out) const {
  JsonLimits limits;
  limits.max_bytes = kJsonAmplification * text.size() + 4096;
  limits.counted_field = "frames";
  limits.max_counted = static_cast<size_t>(options_.max_frames_per_request);
  JsonLimit passed = JsonLimit::kNone;
  Result<json> parsed = ParseJson(text, source, limits, &passed);
  if (parsed.ok()) {
    *out = std::move(*parsed);
    return std::nullopt;
  }
  switch (passed) {
    case JsonLimit::kCounted:
      return ErrorReply(413, "too_many_frames",
                        "more than " + std::to_string(options_.max_frames_per_request) +
                            " frames in one request; the limit is " + std::to_string(options_.max_frames_per_request));
    case JsonLimit::kBytes:
      return ErrorReply(413, "body_too_large",
                        parsed.status().message() + " (" + std::to_string(kJsonAmplification) +
                            " times its size): too many small values");
    case JsonLimit::kNone: break;
  }
  return ErrorReply(400, "invalid_json", parsed.status().message());
}

Reply Service::Health() const { return JsonReply(200, {{"status", "alive"}}); }

Reply Service::Ready() const {
  if (shutting_down_) return ShuttingDown();
  if (shared_ && !shared_->Ping()) {
    return StoreUnavailable(Status::IoError("the session store redis://" + shared_->address().host + ":" +
                                            std::to_string(shared_->address().port) + " does not answer"));
  }
  json lambdas = json::array();
  for (const auto& [lambda, engine] : engines_) lambdas.push_back(lambda);
  return JsonReply(200, {{"status", "ready"}, {"lambdas", lambdas}});
}

Reply Service::MetricsText() const {
  Reply r;
  r.file = metrics_->Prometheus();
  r.content_type = "text/plain; version=0.0.4; charset=utf-8";
  return r;
}

Reply Service::Models() const {
  json models = json::array();
  const Armature& armature = CanonicalArmature();
  int end_sites = 0;
  for (const std::string& name : armature.names) end_sites += name.ends_with("/End");
  for (const auto& [lambda, engine] : engines_) {
    json classes = json::array();
    for (const PoseClass& c : engine.model->classes()) {
      classes.push_back({{"name", c.name},
                         {"heading_center", c.ry_center},
                         {"heading_half_width", c.ry_half_width},
                         {"angle_encoders", c.angle_channels.size()}});
    }
    models.push_back({{"lambda", lambda},
                      {"default", lambda == default_lambda_},
                      {"parameters", engine.model->ParameterCount()},
                      {"classes", classes},
                      {"armature", {{"name", "cmu-daz-canonical"},
                                    {"joints", armature.joint_count() - end_sites},
                                    {"end_sites", end_sites},
                                    {"channels", canonical::kChannelCount},
                                    {"units", "mm"}}}});
  }
  return JsonReply(200, {{"default_lambda", default_lambda_}, {"models", models}});
}

Reply Service::Skeleton() const {
  const Armature& armature = CanonicalArmature();
  json channels = json::array();
  for (int c = 0; c < canonical::kChannelCount; ++c) channels.push_back(armature.ChannelName(c));
  return JsonReply(200, {{"hierarchy", FormatBvhHierarchy(armature)}, {"channels", channels}});
}

Result<Service::Engine*> Service::EngineFor(const json& request, double* lambda) {
  Result<double> asked = NumberField(request, "lambda", kMinLambda, kMaxLambda, default_lambda_);
  if (!asked.ok()) return asked.status();
  for (auto& [l, engine] : engines_) {
    if (std::fabs(l - *asked) < 1e-6) {
      *lambda = l;
      return &engine;
    }
  }
  std::string loaded;
  for (const auto& [l, engine] : engines_) loaded += (loaded.empty() ? "" : ", ") + LambdaLabel(l);
  return Status::NotFound("no model for lambda " + LambdaLabel(*asked) + " (loaded: " + loaded + ")");
}

std::optional<Reply> Service::ReadFrameValues(const json& request, std::vector<const json*>* values) const {
  Result<std::vector<const json*>> found = FrameValues(request);
  if (!found.ok()) return BadRequest("invalid_request", found.status());
  if (static_cast<int>(found->size()) > options_.max_frames_per_request) {
    return ErrorReply(413, "too_many_frames",
                      std::to_string(found->size()) + " frames in one request; the limit is " +
                          std::to_string(options_.max_frames_per_request));
  }
  *values = std::move(*found);
  return std::nullopt;
}

std::optional<Reply> Service::FindEngine(const json& request, Engine** engine, double* lambda) {
  Result<Engine*> found = EngineFor(request, lambda);
  if (found.ok()) {
    *engine = *found;
    return std::nullopt;
  }
  return BadRequest(found.status().code() == Status::Code::kNotFound ? "unknown_lambda" : "invalid_request",
                    found.status());
}

std::optional<Reply> Service::ReadStateless(const json& request, StatelessFrames* out) {
  const auto start = Clock::now();
  if (!request.is_object()) return ErrorReply(400, "invalid_request", "the request must be a JSON object");
  if (std::optional<Reply> refused = FindEngine(request, &out->engine, &out->lambda)) return refused;
  Result<int> width = IntegerField(request, "width", 1, kMaxFrameSide),
              height = IntegerField(request, "height", 1, kMaxFrameSide);
  Result<double> threshold = NumberField(request, "threshold", keypoints::kMinConfidenceThreshold, 1.0,
                                               keypoints::kDefaultConfidenceThreshold);
  Result<std::optional<KeypointFormat>> format = FormatField(request);
  Result<Coordinates> coordinates = CoordinatesField(request);
  for (const Status& s : {width.status(), height.status(), threshold.status(), format.status(), coordinates.status()}) {
    if (!s.ok()) return BadRequest("invalid_request", s);
  }
  Result<Camera> camera = CameraField(request, *width, *height);
  if (!camera.ok()) return BadRequest("invalid_request", camera.status());
  std::vector<const json*> values;
  if (std::optional<Reply> refused = ReadFrameValues(request, &values)) return refused;
  out->camera = *camera;
  Result<DetectionFrames> frames =
      ParseDetections(values, {*format, *coordinates, out->camera, static_cast<float>(*threshold)});
  if (!frames.ok()) return BadRequest("invalid_keypoints", frames.status());
  out->frames = std::move(*frames);
  out->parse_ms = Milliseconds(start);
  return std::nullopt;
}

std::optional<Reply> Service::FindRefiner(const json& request, RefineOptions* options,
                                          std::shared_ptr<const Refiner>* refiner) const {
  Result<RefineOptions> asked = RefineField(request);
  if (!asked.ok()) return BadRequest("invalid_request", asked.status());
  *options = *asked;
  refiner->reset();
  if (!asked->enabled) return std::nullopt;
  if (!limits_) {
    return ErrorReply(400, "invalid_request", "refine: this server has no channel limits (" + options_.models_dir +
                                                  "/channel-limits.json), so it cannot refine");
  }
  Result<std::shared_ptr<const Refiner>> made = Refiner::Create(*asked, *limits_);
  if (!made.ok()) return BadRequest("invalid_request", made.status());
  *refiner = *made;
  return std::nullopt;
}

json Service::AppendToMotion(const Engine& engine, const DetectionFrames& frames, TrackedMotion* motion) {
  const int first = motion->frames();
  const std::vector<TrackedMotion::Output> outputs = motion->Append(frames, *engine.batcher);
  auto result_of = [&](const TrackedMotion::Output& o) {
    return FrameJson(o.no_person ? "no_person" : ResultName(o.estimate.result), &o.estimate, engine.class_names,
                     o.row ? &*o.row : nullptr);
  };
  json out = json::array();
  if (motion->mode() == PeopleMode::kMain) {
    for (const TrackedMotion::Output& o : outputs) out.push_back(result_of(o));
    return out;
  }
  // "all": per frame, the tracked people in it by person id.
  for (int f = 0; f < frames.frames(); ++f) out.push_back({{"people", json::array()}});
  for (const TrackedMotion::Output& o : outputs) {
    json person = result_of(o);
    person["person"] = o.person;
    person["confirmed"] = o.confirmed;
    out[o.frame - first]["people"].push_back(std::move(person));
  }
  return out;
}

std::optional<Reply> Service::CheckPersonFrames(const TrackedMotion& motion, const DetectionFrames& frames, int limit,
                                                const std::string& what) {
  if (motion.mode() == PeopleMode::kMain) return std::nullopt;  // frames, checked as such
  const int added = motion.PersonFramesAdded(frames);
  if (motion.person_frames() + added <= limit) return std::nullopt;
  return ErrorReply(413, what == "request" ? "too_many_frames" : "session_full",
                    "the " + what + " holds " + std::to_string(motion.person_frames()) + " person-frames; " +
                        std::to_string(added) + " more (every tracked person's frames, and one per track started) " +
                        "would pass the limit of " + std::to_string(limit));
}

namespace {

// One person of an "all" session or conversion, as the people lists give it.
json PersonJson(const TrackInfo& info) {
  return {{"person", info.id},
          {"detector_id", info.detector_id},
          {"first_frame", info.first_frame},
          {"last_frame", info.last_frame},
          {"frames", info.last_frame - info.first_frame + 1},
          {"observed_frames", info.observed},
          {"ended", info.ended}};
}

json OptionalId(int id) { return id < 0 ? json(nullptr) : json(id); }

std::string JoinIds(const std::vector<int>& ids) {
  std::string out;
  for (int id : ids) out += (out.empty() ? "" : ", ") + std::to_string(id);
  return out.empty() ? "none yet" : out;
}

// The "proportions" field (request.h) applied to `refiner`: a list refits
// through those lengths; "auto" is left to the caller (out->estimate), or
// refused with `no_auto` as the reason when the request cannot estimate.
std::optional<Reply> ApplyProportions(const json& request, const RefineOptions& refine, const char* no_auto,
                                      ProportionsRequest* out, std::shared_ptr<const Refiner>* refiner) {
  Result<ProportionsRequest> asked = ProportionsField(request, refine.enabled);
  if (!asked.ok()) return BadRequest("invalid_request", asked.status());
  if (asked->estimate && no_auto) return ErrorReply(400, "invalid_request", std::string("\"proportions\" \"auto\": ") + no_auto);
  *out = *asked;
  if (*refiner && !asked->given.canonical()) {
    Result<std::shared_ptr<const Refiner>> made = (*refiner)->WithProportions(asked->given);
    if (!made.ok()) return BadRequest("invalid_request", made.status());
    *refiner = *made;
  }
  return std::nullopt;
}

}  // namespace

// An estimate request read and checked, its frames on their way through the
// batcher (Service::Estimate, StartEstimate).
struct Service::PendingEstimate {
  Clock::time_point start = Clock::now(), estimate_start;
  StatelessFrames e;
  RefineOptions refine;
  std::shared_ptr<const Refiner> refiner;
  ProportionsRequest proportions;
  ParsedFrames selected;
  std::vector<PoseEstimate> estimates;
};

std::optional<Reply> Service::ReadEstimate(const json& request, PendingEstimate* p) {
  if (std::optional<Reply> refused = ReadStateless(request, &p->e)) return *refused;
  if (std::optional<Reply> refused = FindRefiner(request, &p->refine, &p->refiner)) return *refused;
  if (std::optional<Reply> refused = ApplyProportions(
          request, p->refine, "the frames of /v1/estimate are independent and one frame cannot estimate them; give the "
          "8 factors, or ask /v1/bvh", &p->proportions, &p->refiner)) {
    return *refused;
  }
  // Single frames have no sequence to learn a floor from: they stay in the camera frame.
  if (Result<bool> floor = FloorField(request, false); !floor.ok() || *floor) {
    return ErrorReply(400, "invalid_request",
                      floor.ok() ? "floor: /v1/estimate keeps the camera frame (a single frame has no floor to learn); "
                                   "ask /v1/bvh or a session for \"floor\": true"
                                 : floor.status().message());
  }
  p->selected = SelectedPeople(p->e.frames);  // frames are independent: each frame's main person
  p->estimates.resize(p->selected.points.size());
  p->estimate_start = Clock::now();
  return std::nullopt;
}

Reply Service::EstimateReply(PendingEstimate& p) {
  const double estimate_ms = Milliseconds(p.estimate_start);
  const auto refine_start = Clock::now();
  if (p.refiner) p.refiner->RefineFrames(p.selected.points, p.e.camera, p.estimates);  // frames of a batch are independent
  const double refine_ms = Milliseconds(refine_start);
  static const std::string kDefaultRefine = RefineJson(RefineOptions{}).dump();  // most requests' (no "refine")
  const std::string refine = p.refine == RefineOptions{} ? kDefaultRefine : RefineJson(p.refine).dump();
  Reply r;
  r.text = EstimateReplyText({.classes = p.e.engine->class_names,
                              .lambda = p.e.lambda,
                              .source = p.selected.source,
                              .estimates = p.estimates,
                              .refine_json = refine,
                              .proportions = p.proportions.Describe(),
                              .parse_ms = p.e.parse_ms,
                              .estimate_ms = estimate_ms,
                              .refine_ms = refine_ms,
                              .start = p.start});
  return r;
}

Reply Service::Estimate(const json& request) {
  PendingEstimate p;
  if (std::optional<Reply> refused = ReadEstimate(request, &p)) return *refused;
  p.e.engine->batcher->Estimate(p.selected.points, p.estimates);
  return EstimateReply(p);
}

void Service::StartEstimate(const json& request, std::function<void(Reply)> done, CompletionSink* sink) {
  auto p = std::make_shared<PendingEstimate>();
  if (std::optional<Reply> refused = ReadEstimate(request, p.get())) {
    done(std::move(*refused));
    if (sink) sink->Flush();
    return;
  }
  BatchingEstimator& batcher = *p->e.engine->batcher;
  const std::span<const Keypoints2D> points = p->selected.points;
  const std::span<PoseEstimate> estimates = p->estimates;
  batcher.Submit(points, estimates, {}, [p = std::move(p), done = std::move(done)] { done(EstimateReply(*p)); }, sink);
}

std::vector<BatchingEstimator::Hold> Service::HoldBatches() {
  std::vector<BatchingEstimator::Hold> holds;
  for (auto& [lambda, engine] : engines_) holds.emplace_back(engine.batcher.get());
  return holds;
}

Reply Service::Convert(const json& request) {
  const json& fields = request.is_object() ? request : json::object();
  Result<double> fps = NumberField(fields, "fps", kMinFps, kMaxFps, kDefaultFps);
  if (!fps.ok()) return BadRequest("invalid_request", fps.status());
  // The whole sequence is known: smoothed as `mocapnet convert` does by default.
  TemporalOptions defaults;
  defaults.filter = FilterMode::kOffline;
  Result<TemporalOptions> temporal = TemporalField(fields, defaults);
  if (!temporal.ok()) return BadRequest("invalid_request", temporal.status());
  RefineOptions refine;
  std::shared_ptr<const Refiner> refiner;
  if (std::optional<Reply> refused = FindRefiner(fields, &refine, &refiner)) return *refused;
  ProportionsRequest proportions;  // "auto": estimated from the whole request, as `mocapnet convert`
  if (std::optional<Reply> refused = ApplyProportions(fields, refine, nullptr, &proportions, &refiner)) return *refused;
  Result<PeopleMode> people = PeopleField(fields);
  if (!people.ok()) return BadRequest("invalid_request", people.status());
  StatelessFrames e;
  if (std::optional<Reply> refused = ReadStateless(request, &e)) return *refused;
  Result<bool> floor = FloorField(fields, kDefaultFloor);
  if (!floor.ok()) return BadRequest("invalid_request", floor.status());
  Result<TrackedMotion> motion = TrackedMotion::Create(*people, *temporal, *fps, *e.engine->model, refiner, e.camera);
  if (!motion.ok()) return BadRequest("invalid_request", motion.status());
  const int limit = std::max(options_.sessions.max_frames, options_.max_frames_per_request);
  if (std::optional<Reply> refused = CheckPersonFrames(*motion, e.frames, limit, "request")) return *refused;
  motion->SetFloor(*floor);
  motion->SetEstimateProportions(proportions.estimate);
  AppendToMotion(*e.engine, e.frames, &*motion);
  if (*people == PeopleMode::kAll) {
    // Every person's BVH in order of first appearance: people[k] is
    // `mocapnet convert --people all`'s person-<k>.bvh.
    json list = json::array();
    for (int id : motion->confirmed()) {
      json person = PersonJson(motion->tracker().tracks()[id]);
      FloorEstimate estimate;
      person["bvh"] = FormatBvh(motion->person(id)->Finish(&estimate));
      if (*floor) person["floor"] = DescribeFloor(estimate);
      list.push_back(std::move(person));
    }
    return JsonReply(200, {{"frames", motion->frames()},
                           {"people_mode", "all"},
                           {"main_person", OptionalId(motion->first_main())},
                           {"unconfirmed_tracks", motion->tracker().tracks().size() - list.size()},
                           {"people", list},
                           {"temporal", DescribeTemporalOptions(*temporal)},
                           {"refine", DescribeRefineOptions(refine)},
                           {"proportions", proportions.Describe()},
                           {"floor", *floor ? "floor: per person" : "floor: off (camera frame)"}});
  }
  Reply r;
  FloorEstimate estimate;
  r.file = FormatBvh(motion->main().Finish(&estimate));
  r.content_type = kBvhContentType;
  r.body = {{"frames", motion->frames()},
            {"estimated", motion->main().assembler().estimated()},
            {"filename", "mocapnet.bvh"},
            {"temporal", DescribeTemporalOptions(*temporal)},
            {"refine", DescribeRefineOptions(refine)},
            {"proportions", proportions.Describe()},
            {"floor", *floor ? DescribeFloor(estimate) : "floor: off (camera frame)"}};
  if (const std::optional<ProportionFit>& fit = motion->main_proportions(); fit && fit->estimated) {
    r.body["proportions_estimated"] = FormatBodyProportions(fit->proportions);
  }
  return r;
}

std::optional<Reply> Service::ReadSessionSettings(const json& request, SessionSettings* settings, Engine** engine,
                                                  std::optional<TrackedMotion>* motion) {
  if (!request.is_object()) return ErrorReply(400, "invalid_request", "the request must be a JSON object");
  if (std::optional<Reply> refused = FindEngine(request, engine, &settings->lambda)) return *refused;
  Result<int> width = IntegerField(request, "width", 1, kMaxFrameSide),
              height = IntegerField(request, "height", 1, kMaxFrameSide);
  Result<double> fps = NumberField(request, "fps", kMinFps, kMaxFps, kDefaultFps);
  Result<double> threshold = NumberField(request, "threshold", keypoints::kMinConfidenceThreshold, 1.0,
                                               keypoints::kDefaultConfidenceThreshold);
  for (const Status& s : {width.status(), height.status(), fps.status(), threshold.status()}) {
    if (!s.ok()) return BadRequest("invalid_request", s);
  }
  settings->width = *width;
  settings->height = *height;
  settings->fps = *fps;
  settings->threshold = static_cast<float>(*threshold);
  Result<Camera> camera = CameraField(request, settings->width, settings->height);
  if (!camera.ok()) return BadRequest("invalid_request", camera.status());
  settings->camera = *camera;
  Result<TemporalOptions> temporal = TemporalField(request, TemporalOptions{});
  if (!temporal.ok()) return BadRequest("invalid_request", temporal.status());
  settings->temporal = *temporal;
  if (std::optional<Reply> refused = FindRefiner(request, &settings->refine, &settings->refiner)) return *refused;
  // "auto": the live rows through the armature's lengths, the complete BVH through the estimated ones.
  if (std::optional<Reply> refused =
          ApplyProportions(request, settings->refine, nullptr, &settings->proportions, &settings->refiner)) {
    return *refused;
  }
  Result<PeopleMode> people = PeopleField(request);
  if (!people.ok()) return BadRequest("invalid_request", people.status());
  settings->people = *people;
  Result<TrackedMotion> made = TrackedMotion::Create(settings->people, settings->temporal, settings->fps,
                                                     *(*engine)->model, settings->refiner, settings->camera);
  Result<bool> floor = FloorField(request, kDefaultFloor);
  if (!floor.ok()) return BadRequest("invalid_request", floor.status());
  settings->floor = *floor;
  if (!made.ok()) return BadRequest("invalid_request", made.status());
  made->SetFloor(settings->floor);
  made->SetProportionsAtFinish(settings->proportions.estimate);
  motion->emplace(std::move(*made));
  return std::nullopt;
}

json Service::SettingsJson(const SessionSettings& settings) {
  // Intrinsics, not the fov asked for: the camera exactly as it was derived.
  return {{"lambda", settings.lambda},
          {"width", settings.width},
          {"height", settings.height},
          {"fps", settings.fps},
          {"threshold", settings.threshold},
          {"camera", {{"fx", settings.camera.fx}, {"fy", settings.camera.fy}, {"cx", settings.camera.cx},
                      {"cy", settings.camera.cy}}},
          {"temporal", TemporalJson(settings.temporal)},
          {"refine", RefineJson(settings.refine)},
          {"proportions", ProportionsJson(settings.proportions)},
          {"people", PeopleModeName(settings.people)},
          {"floor", settings.floor}};
}

Reply Service::OpenSession(const json& request, const std::string& client) {
  if (shutting_down_) return ShuttingDown();
  SessionSettings settings;
  Engine* engine = nullptr;
  std::optional<TrackedMotion> motion;
  if (std::optional<Reply> refused = ReadSessionSettings(request, &settings, &engine, &motion)) return *refused;
  const auto proposed = request.find("session");
  if (proposed != request.end() && !proposed->is_string()) {
    return ErrorReply(400, "invalid_request", "\"session\" must be a string of 32 hex digits");
  }
  std::string id = proposed == request.end() ? "" : proposed->get<std::string>();
  Status opened = Status::Ok();
  if (shared_) {
    if (!id.empty() && !IsSessionId(id)) {
      return ErrorReply(400, "invalid_request", "session id '" + id.substr(0, 64) + "' is not 32 lowercase hex digits");
    }
    if (id.empty()) id = sessions_.NewId();
    opened = shared_->Create(id, SettingsJson(settings).dump(), client);
    // The record is the session; the cache only saves a replay, so a full
    // cache (every session busy) is no refusal.
    if (opened.ok()) sessions_.Open(settings, std::move(*motion), id, client).IgnoreError();
  } else {
    Result<std::shared_ptr<Session>> session = sessions_.Open(settings, std::move(*motion), id, client);
    opened = session.status();
    if (session.ok()) id = (*session)->id;
  }
  if (!opened.ok()) {
    switch (opened.code()) {
      case Status::Code::kInvalidArgument: return BadRequest("invalid_request", opened);
      case Status::Code::kIoError:
      case Status::Code::kCorrupt: return StoreUnavailable(opened);
      case Status::Code::kResourceExhausted: {
        Reply r = ErrorReply(429, "too_many_client_sessions", opened.message());
        r.retry_after_s = 1;
        return r;
      }
      default: {
        Reply r = ErrorReply(503, "too_many_sessions", opened.message());
        r.retry_after_s = 1;
        return r;
      }
    }
  }
  metrics_->CountSessionOpened();
  metrics_->SetOpenSessions(sessions_.open());
  log_->Log(LogLevel::kInfo, "session_opened",
            {{"session", SessionLogName(id)}, {"lambda", LambdaLabel(settings.lambda)}, {"fps", settings.fps},
             {"people", PeopleModeName(settings.people)}});
  return JsonReply(201,
          {{"session", id},
           {"lambda", settings.lambda},
           {"width", settings.width},
           {"height", settings.height},
           {"fps", settings.fps},
           {"threshold", settings.threshold},
           {"camera", {{"fov", settings.camera.FovDegrees()}, {"fx", settings.camera.fx}, {"fy", settings.camera.fy},
                       {"cx", settings.camera.cx}, {"cy", settings.camera.cy}}},
           {"max_frames", options_.sessions.max_frames},
           {"idle_timeout_s", options_.sessions.idle_timeout.count()},
           {"temporal", TemporalJson(settings.temporal)},
           {"temporal_description", DescribeTemporalOptions(settings.temporal)},
           {"refine", RefineJson(settings.refine)},
           {"refine_description", DescribeRefineOptions(settings.refine)},
           {"proportions", settings.proportions.Describe()},
           {"people", PeopleModeName(settings.people)},
           {"floor", settings.floor}});
}

Result<std::shared_ptr<Session>> Service::FindSession(const std::string& id, const std::string& client, Reply* error) {
  // Without keys a client is its address, which may change (NAT, proxies):
  // then the unguessable id alone grants access.
  const std::string owner = access_.keys_required() ? client : "";
  Result<std::shared_ptr<Session>> session = sessions_.Find(id, owner);
  if (!session.ok()) {
    const bool expired = sessions_.Expired(id, owner);
    *error = ErrorReply(expired ? 410 : 404, expired ? "session_expired" : "unknown_session",
                        session.status().message());
  }
  return session;
}

Reply Service::AppendFrames(const std::string& id, const json& request, const std::string& client) {
  Reply error;
  std::shared_ptr<Session> found;
  if (shared_) {
    found = FindShared(id, client, &error);
  } else if (Result<std::shared_ptr<Session>> session = FindSession(id, client, &error); session.ok()) {
    found = *session;
  }
  if (!found) return error;
  const SessionSettings& settings = found->settings;
  if (!request.is_object()) return ErrorReply(400, "invalid_request", "the request must be a JSON object");
  std::vector<const json*> values;
  if (std::optional<Reply> refused = ReadFrameValues(request, &values)) return *refused;
  Result<int> first_frame = IntegerField(request, "first_frame", 0, options_.sessions.max_frames, -1);
  Result<std::optional<KeypointFormat>> format = FormatField(request);
  Result<Coordinates> coordinates = CoordinatesField(request);
  for (const Status& s : {first_frame.status(), format.status(), coordinates.status()}) {
    if (!s.ok()) return BadRequest("invalid_request", s);
  }
  Result<DetectionFrames> frames = ParseDetections(values, {*format, *coordinates, settings.camera, settings.threshold});
  if (!frames.ok()) return BadRequest("invalid_keypoints", frames.status());
  double lambda = 0;
  Result<Engine*> engine = EngineFor({{"lambda", settings.lambda}}, &lambda);
  if (!engine.ok()) return ErrorReply(500, "internal", engine.status().message());
  if (shared_) return AppendShared(id, client, **engine, *frames, *first_frame);
  return AppendLocked(*found, **engine, *frames, *first_frame);
}

namespace {

Reply OutOfOrder(int had, int first_frame, std::chrono::milliseconds waited) {
  return ErrorReply(409, "out_of_order",
                    "frames " + std::to_string(had) + ".." + std::to_string(first_frame - 1) +
                        " did not arrive within " + std::to_string(waited.count()) +
                        " ms before this append of frame " + std::to_string(first_frame) + " onwards");
}

Reply SessionConflict(const std::string& id) {
  Reply r = ErrorReply(409, "session_conflict",
                       "session " + id + " was changed by other replicas " + std::to_string(kSharedAttempts) +
                           " times while this request tried to use it; retry");
  r.retry_after_s = 1;
  return r;
}

// A frame's reply entry as the store records it: without what depends on how
// the frames were split into appends (whether a track was confirmed yet).
std::string RowRecord(json entry) {
  if (entry.contains("people")) {
    for (json& person : entry["people"]) person.erase("confirmed");
  }
  return entry.dump();
}

}  // namespace

std::optional<Reply> Service::CheckAppend(const Session& session, const DetectionFrames& frames,
                                          int first_frame) const {
  if (first_frame >= 0 && first_frame != session.motion.frames()) {
    return ErrorReply(409, "already_appended",
                      "first_frame " + std::to_string(first_frame) + " was already appended; the next frame is " +
                          std::to_string(session.motion.frames()));
  }
  if (session.motion.frames() + frames.frames() > options_.sessions.max_frames) {
    return ErrorReply(413, "session_full",
                      "the session holds " + std::to_string(session.motion.frames()) + " frames; " +
                          std::to_string(frames.frames()) + " more would pass the limit of " +
                          std::to_string(options_.sessions.max_frames));
  }
  return CheckPersonFrames(session.motion, frames, options_.sessions.max_frames, "session");
}

Reply Service::AppendLocked(Session& session, const Engine& engine, const DetectionFrames& frames, int first_frame) {
  MutexLock lock(&session.mutex);
  session.last_used = Clock::now();
  if (first_frame >= 0 && first_frame > session.motion.frames()) {
    const int had = session.motion.frames();
    if (!session.WaitForTurn(first_frame, options_.reorder_wait) && !session.closed) {
      return OutOfOrder(had, first_frame, options_.reorder_wait);
    }
  }
  if (session.closed) return ErrorReply(404, "unknown_session", "session " + session.id + " was closed");
  if (std::optional<Reply> refused = CheckAppend(session, frames, first_frame)) return *refused;
  const int first = session.motion.frames();
  const json out = AppendToMotion(engine, frames, &session.motion);
  session.last_used = Clock::now();
  session.NotifyAppended();
  PublishFrames(session, first, out);
  return JsonReply(200, {{"session", session.id}, {"first_frame", first}, {"frames", out},
                     {"total_frames", session.motion.frames()}});
}

void Service::PublishFrames(Session& session, int first, const json& frames) {
  if (session.events.subscribers() == 0) return;  // nobody follows: no text to make
  std::vector<SessionEvent> events;
  events.reserve(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    json event = frames[i];
    event["frame"] = first + static_cast<int>(i);
    events.push_back({first + static_cast<int>(i),
                      std::make_shared<const std::string>(event.dump(-1, ' ', false, json::error_handler_t::replace))});
  }
  session.events.Publish(events);
}

std::shared_ptr<Session> Service::FindShared(const std::string& id, const std::string& client, Reply* error) {
  const std::string owner = OwnerFilter(client);
  if (Result<std::shared_ptr<Session>> cached = sessions_.Find(id, owner); cached.ok()) return *cached;
  const std::string missing = "no session " + id.substr(0, 64) + " in the session store (never opened, closed, or idle for more than " +
                              std::to_string(options_.sessions.idle_timeout.count()) + " s)";
  if (!IsSessionId(id)) {
    *error = ErrorReply(404, "unknown_session", missing);
    return nullptr;
  }
  Result<std::optional<RedisSessionStore::Record>> record = shared_->Load(id);
  if (!record.ok()) {
    *error = StoreUnavailable(record.status());
    return nullptr;
  }
  if (!*record || (!owner.empty() && (*record)->owner != owner)) {
    // No record: it may have lapsed (410, as in memory) rather than never been.
    const Result<bool> lapsed = *record ? Result<bool>(false) : shared_->Lapsed(id, owner);
    if (!lapsed.ok()) {
      *error = StoreUnavailable(lapsed.status());
    } else if (*lapsed) {
      *error = ErrorReply(410, "session_expired", "session " + id + " expired after " +
                                                      std::to_string(options_.sessions.idle_timeout.count()) +
                                                      " s idle (the session store no longer holds it)");
    } else {
      *error = ErrorReply(404, "unknown_session", missing);
    }
    return nullptr;
  }
  const json stored = json::parse((*record)->settings, nullptr, false);
  SessionSettings settings;
  Engine* engine = nullptr;
  std::optional<TrackedMotion> motion;
  if (std::optional<Reply> refused = ReadSessionSettings(stored, &settings, &engine, &motion)) {
    *error = ErrorReply(500, "internal", "session " + id + ": this replica cannot read its settings in the session store: " +
                                             refused->body["error"].value("message", ""));
    return nullptr;
  }
  Result<std::shared_ptr<Session>> opened = sessions_.Open(settings, std::move(*motion), id, (*record)->owner);
  if (opened.ok()) {
    metrics_->SetOpenSessions(sessions_.open());
    return *opened;
  }
  // Another request cached it meanwhile; or every cached session is busy.
  if (Result<std::shared_ptr<Session>> cached = sessions_.Find(id, owner); cached.ok()) return *cached;
  *error = ErrorReply(503, "too_many_sessions", "this replica serves " + std::to_string(sessions_.open()) +
                                                   " busy sessions, its limit; retry later");
  error->retry_after_s = 1;
  return nullptr;
}

void Service::DropCached(Session& session) {
  sessions_.Drop(session);
  session.closed = true;
  session.NotifyAppended();
  session.events.End();  // its followers reconnect, to the copy the store's record rebuilds
  metrics_->SetOpenSessions(sessions_.open());
}

Service::Step Service::Sync(Session& session, std::optional<Reply>* error) {
  Result<int> committed = shared_->Touch(session.id, session.owner);
  if (!committed.ok()) {
    *error = StoreUnavailable(committed.status());
    return Step::kDone;
  }
  if (*committed < 0) {
    DropCached(session);
    *error = ErrorReply(404, "unknown_session",
                        "session " + session.id + " is no longer in the session store: closed, idle for more than " +
                            std::to_string(options_.sessions.idle_timeout.count()) + " s, or lost by the store");
    return Step::kDone;
  }
  if (*committed < session.motion.frames()) {  // not the record this state was built from
    DropCached(session);
    return Step::kAgain;
  }
  double lambda = 0;
  Result<Engine*> engine = EngineFor({{"lambda", session.settings.lambda}}, &lambda);
  if (!engine.ok()) {
    *error = ErrorReply(500, "internal", engine.status().message());
    return Step::kDone;
  }
  // In pieces of a request's size, so a long takeover holds bounded memory.
  const int chunk = std::max(1, options_.max_frames_per_request);
  for (int from = session.motion.frames(); from < *committed; from = session.motion.frames()) {
    const int to = std::min(*committed, from + chunk);
    std::vector<std::string> inputs, rows;
    if (Status got = shared_->Frames(session.id, from, to, &inputs, &rows); !got.ok()) {
      if (got.code() == Status::Code::kNotFound) {
        DropCached(session);
        return Step::kAgain;  // deleted or replaced meanwhile
      }
      *error = StoreUnavailable(got);
      return Step::kDone;
    }
    DetectionFrames frames;
    for (int f = from; f < to; ++f) {
      const std::string what = "session store: session " + session.id + " frame " + std::to_string(f);
      if (Status decoded = DecodeFrameInput(inputs[f - from], what, &frames); !decoded.ok()) {
        DropCached(session);
        *error = ErrorReply(500, "internal", decoded.message());
        return Step::kDone;
      }
    }
    const json out = AppendToMotion(**engine, frames, &session.motion);
    metrics_->CountReplayed(to - from);
    for (int f = from; f < to; ++f) {
      if (RowRecord(out[f - from]) == rows[f - from]) continue;
      DropCached(session);
      *error = ErrorReply(500, "internal",
                          "session " + session.id + " frame " + std::to_string(f) +
                              ": replayed here it gives another result than the replica that appended it "
                              "(do all replicas load the same models?)");
      return Step::kDone;
    }
  }
  return Step::kDone;
}

std::shared_ptr<Session> Service::Acquire(const std::string& id, const std::string& client,
                                          std::unique_lock<Mutex>* lock, Reply* error) {
  if (!shared_) {
    Result<std::shared_ptr<Session>> found = FindSession(id, client, error);
    if (!found.ok()) return nullptr;
    *lock = std::unique_lock<Mutex>((*found)->mutex);
    return *found;
  }
  for (int attempt = 0; attempt < kSharedAttempts; ++attempt) {
    std::shared_ptr<Session> session = FindShared(id, client, error);
    if (!session) return nullptr;
    *lock = std::unique_lock<Mutex>(session->mutex);
    session->mutex.AssertHeld();
    if (session->closed) continue;  // dropped from the cache meanwhile: look again
    std::optional<Reply> failed;
    const Step step = Sync(*session, &failed);
    if (failed) {
      *error = *failed;
      lock->unlock();
      return nullptr;
    }
    if (step == Step::kDone) return session;
  }
  if (lock->owns_lock()) lock->unlock();
  *error = SessionConflict(id);
  return nullptr;
}

Service::Step Service::WaitForTurnShared(Session& session, int first_frame, std::optional<Reply>* error) {
  const auto deadline = Clock::now() + options_.reorder_wait;
  const int had = session.motion.frames();
  while (session.motion.frames() < first_frame) {
    const auto now = Clock::now();
    if (now >= deadline) {
      *error = OutOfOrder(had, first_frame, options_.reorder_wait);
      return Step::kDone;
    }
    // Woken by an append on this replica, or polling for one on another.
    session.WaitForTurn(first_frame,
                        std::min<std::chrono::milliseconds>(
                            kTurnPoll, std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now) +
                                           std::chrono::milliseconds(1)));
    if (session.closed) return Step::kAgain;
    const Step step = Sync(session, error);
    if (*error || step == Step::kAgain) return step;
  }
  return Step::kDone;
}

Service::Step Service::CommitAppend(Session& session, const Engine& engine, const DetectionFrames& frames,
                                    Reply* reply) {
  const int first = session.motion.frames();
  const json out = AppendToMotion(engine, frames, &session.motion);
  std::vector<std::string> inputs, rows;
  for (int f = 0; f < frames.frames(); ++f) {
    inputs.push_back(EncodeFrameInput(frames, f));
    rows.push_back(RowRecord(out[f]));
  }
  Result<RedisSessionStore::CommitOutcome> outcome = shared_->Commit(session.id, session.owner, first, inputs, rows);
  // Not committed (or not known to be): the state here is ahead of the record.
  if (!outcome.ok() || !outcome->committed) DropCached(session);
  if (!outcome.ok()) {
    *reply = StoreUnavailable(outcome.status());
    return Step::kDone;
  }
  if (!outcome->committed && outcome->next_frame < 0) {
    *reply = ErrorReply(404, "unknown_session", "session " + session.id + " was closed or expired meanwhile");
    return Step::kDone;
  }
  if (!outcome->committed) return Step::kAgain;  // another replica appended first
  session.last_used = Clock::now();
  session.NotifyAppended();
  PublishFrames(session, first, out);
  *reply = JsonReply(200, {{"session", session.id}, {"first_frame", first}, {"frames", out},
                           {"total_frames", session.motion.frames()}});
  return Step::kDone;
}

Reply Service::AppendShared(const std::string& id, const std::string& client, const Engine& engine,
                            const DetectionFrames& frames, int first_frame) {
  for (int attempt = 0; attempt < kSharedAttempts; ++attempt) {
    std::unique_lock<Mutex> lock;
    Reply error;
    std::shared_ptr<Session> session = Acquire(id, client, &lock, &error);
    if (!session) return error;
    session->mutex.AssertHeld();
    session->last_used = Clock::now();
    std::optional<Reply> failed;
    if (first_frame >= 0 && WaitForTurnShared(*session, first_frame, &failed) == Step::kAgain) continue;
    if (failed) return *failed;
    if (std::optional<Reply> refused = CheckAppend(*session, frames, first_frame)) return *refused;
    Reply reply;
    if (CommitAppend(*session, engine, frames, &reply) == Step::kDone) return reply;
  }
  return SessionConflict(id);
}

Reply Service::SessionBvh(const std::string& id, const json& query, const std::string& client) {
  std::optional<int> person;
  if (const auto it = query.find("person"); query.is_object() && it != query.end()) {
    Result<int> asked = PersonIdValue(*it, "person");
    if (!asked.ok()) return BadRequest("invalid_request", asked.status());
    person = *asked;
  }
  Reply error;
  std::unique_lock<Mutex> lock;
  std::shared_ptr<Session> found = Acquire(id, client, &lock, &error);
  if (!found) return error;
  Session& session = *found;
  session.mutex.AssertHeld();
  session.last_used = Clock::now();
  const bool all = session.settings.people == PeopleMode::kAll;
  if (person && !all) {
    return ErrorReply(400, "invalid_request",
                      "person " + std::to_string(*person) + ": this session follows the main performer (\"people\": "
                      "\"main\"); open the session with \"people\": \"all\" for one BVH per person");
  }
  if (!person && all) {
    return ErrorReply(400, "invalid_request",
                      "this session has one BVH per person (\"people\": \"all\"): give the person (?person=K over "
                      "HTTP, \"person\" over ZeroMQ); its people: " + JoinIds(session.motion.confirmed()));
  }
  const SequenceMotion* motion = all ? session.motion.person(*person) : &session.motion.main();
  if (!motion) {
    return ErrorReply(404, "not_found",
                      "session " + session.id + " has no person " + std::to_string(*person) +
                          " (its people: " + JoinIds(session.motion.confirmed()) + ")");
  }
  Reply r;
  FloorEstimate estimate;
  std::optional<ProportionFit> fit;
  r.file = FormatBvh(session.motion.Finish(*motion, &estimate, &fit));
  r.content_type = kBvhContentType;
  const std::string suffix = all ? "-person-" + std::to_string(*person) : "";
  r.body = {{"session", session.id},
            {"frames", motion->frames()},
            {"filename", "mocapnet-" + session.id + suffix + ".bvh"},
            {"temporal", DescribeTemporalOptions(session.settings.temporal)},
            {"refine", DescribeRefineOptions(session.settings.refine)},
            {"proportions", session.settings.proportions.Describe()},
            {"floor", session.settings.floor ? DescribeFloor(estimate) : "floor: off (camera frame)"}};
  if (all) r.body["person"] = *person;
  if (fit && fit->estimated) r.body["proportions_estimated"] = FormatBodyProportions(fit->proportions);
  return r;
}

Reply Service::SessionPeople(const std::string& id, const std::string& client) {
  Reply error;
  std::unique_lock<Mutex> lock;
  std::shared_ptr<Session> found = Acquire(id, client, &lock, &error);
  if (!found) return error;
  Session& session = *found;
  session.mutex.AssertHeld();
  session.last_used = Clock::now();
  const Tracker& tracker = session.motion.tracker();
  json people = json::array();
  int unconfirmed = 0;
  for (const TrackInfo& info : tracker.tracks()) {
    if (tracker.confirmed(info.id)) people.push_back(PersonJson(info));
    else ++unconfirmed;
  }
  return JsonReply(200, {{"session", session.id},
                         {"people_mode", PeopleModeName(session.settings.people)},
                         {"frames", session.motion.frames()},
                         {"main_person", OptionalId(tracker.main_track())},
                         {"first_main_person", OptionalId(session.motion.first_main())},
                         {"unconfirmed_tracks", unconfirmed},
                         {"people", people}});
}

Reply Service::CloseShared(const std::string& id, const std::string& client) {
  const std::string missing = "no session " + id.substr(0, 64) + " in the session store";
  if (!IsSessionId(id)) return ErrorReply(404, "unknown_session", missing);
  Result<std::optional<RedisSessionStore::Record>> record = shared_->Load(id);
  if (!record.ok()) return StoreUnavailable(record.status());
  const std::string owner = OwnerFilter(client);
  if (!*record || (!owner.empty() && (*record)->owner != owner)) return ErrorReply(404, "unknown_session", missing);
  Result<bool> deleted = shared_->Delete(id, (*record)->owner);
  if (!deleted.ok()) return StoreUnavailable(deleted.status());
  if (!*deleted) return ErrorReply(404, "unknown_session", "session " + id + " was closed");
  sessions_.Close(id);  // this replica's cache; the others find the record gone
  metrics_->SetOpenSessions(sessions_.open());
  log_->Log(LogLevel::kInfo, "session_closed", {{"session", SessionLogName(id)}, {"frames", (*record)->next_frame}});
  return JsonReply(200, {{"session", id}, {"closed", true}, {"frames", (*record)->next_frame}});
}

Reply Service::CloseSession(const std::string& id, const std::string& client) {
  if (shared_) return CloseShared(id, client);
  Reply error;
  Result<std::shared_ptr<Session>> found = FindSession(id, client, &error);
  if (!found.ok()) return error;
  int frames = 0;
  {
    MutexLock lock(&(*found)->mutex);
    frames = (*found)->motion.frames();
  }
  if (!sessions_.Close(id)) return ErrorReply(404, "unknown_session", "session " + id + " was closed");
  metrics_->SetOpenSessions(sessions_.open());
  log_->Log(LogLevel::kInfo, "session_closed", {{"session", SessionLogName(id)}, {"frames", frames}});
  return JsonReply(200, {{"session", id}, {"closed", true}, {"frames", frames}});
}

namespace {

// A session as the list and the event stream's first event describe it.
json SessionSummary(const Session& session, int frames) {
  return {{"session", session.id},
          {"frames", frames},
          {"lambda", session.settings.lambda},
          {"width", session.settings.width},
          {"height", session.settings.height},
          {"fps", session.settings.fps},
          {"people", PeopleModeName(session.settings.people)},
          {"floor", session.settings.floor}};
}

}  // namespace

Reply Service::ListSessions(const std::string& client) {
  json list = json::array();
  for (const std::shared_ptr<Session>& session : sessions_.List(client)) {
    MutexLock lock(&session->mutex);
    if (!session->closed) list.push_back(SessionSummary(*session, session->motion.frames()));
  }
  return JsonReply(200, {{"sessions", list}});
}

Reply Service::OpenEvents(const std::string& id, const std::string& client) {
  Reply error;
  // Subscribed under the session's lock (Acquire's): no frame falls between
  // the count in the first event and the first frame event.
  std::unique_lock<Mutex> lock;
  const std::shared_ptr<Session> found = Acquire(id, client, &lock, &error);
  if (!found) return error;
  // Taken before the stream exists; the stream gives it back when destroyed.
  const int limit = std::min(options_.max_event_streams, options_.http_threads / 2);
  if (++open_streams_ > limit) {
    --open_streams_;
    Reply r = ErrorReply(503, "too_many_streams",
                         std::to_string(limit) + " event streams are open, the server's limit (--max-event-streams, "
                         "at most half of --threads); close one");
    r.retry_after_s = 1;
    return r;
  }
  Session& session = *found;
  session.mutex.AssertHeld();
  session.last_used = Clock::now();
  Reply r;
  r.stream = std::make_shared<EventStream>(found, &open_streams_, SessionSummary(session, session.motion.frames()));
  return r;
}

void Service::ExpireIdleSessions() {
  const int expired = sessions_.ExpireIdle(Clock::now());
  if (expired == 0) return;
  metrics_->SetOpenSessions(sessions_.open());
  if (shared_) return;  // only gone from the cache: the store expires sessions (TTL)
  metrics_->CountSessionsExpired(expired);
  log_->Log(LogLevel::kInfo, "sessions_expired", {{"count", expired}});
}

}  // namespace mocapnet::server
