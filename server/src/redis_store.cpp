#include "redis_store.h"

#include <hiredis.h>

#include <cstdint>
#include <cstdio>
#include <cstring>

namespace mocapnet::server {

namespace {

using Seconds = std::chrono::duration<double>;

constexpr timeval kConnectTimeout{0, 500000};  // a loopback or cluster-local Redis answers far sooner
constexpr timeval kCommandTimeout{5, 0};       // a replay of a long session moves megabytes
constexpr int kPushChunk = 1000;              // RPUSH arguments per call inside the script (Lua's stack)

// How much longer than the record a session's :lapse key lives, in seconds:
// for that long after its idle expiry the id is known to have expired
// (410 session_expired, as the in-memory store answers) instead of unknown.
#define MOCAPNET_LAPSE_EXTRA_S "3600"

// KEYS: meta, inputs, rows, all sessions, the owner's sessions, lapse.
// ARGV: id, settings, owner, ttl, max_sessions, max_per_client.
const char* kCreateScript = R"lua(
local now = tonumber(redis.call('TIME')[1])
redis.call('ZREMRANGEBYSCORE', KEYS[4], '-inf', now)
redis.call('ZREMRANGEBYSCORE', KEYS[5], '-inf', now)
if redis.call('EXISTS', KEYS[1]) == 1 then return 'taken' end
if redis.call('ZCARD', KEYS[4]) >= tonumber(ARGV[5]) then return 'full' end
if redis.call('ZCARD', KEYS[5]) >= tonumber(ARGV[6]) then return 'client_full' end
local ttl = tonumber(ARGV[4])
redis.call('DEL', KEYS[2], KEYS[3])
redis.call('HSET', KEYS[1], 'settings', ARGV[2], 'owner', ARGV[3], 'next_frame', 0)
redis.call('EXPIRE', KEYS[1], ttl)
redis.call('ZADD', KEYS[4], now + ttl, ARGV[1])
redis.call('ZADD', KEYS[5], now + ttl, ARGV[1])
redis.call('EXPIRE', KEYS[5], ttl)
redis.call('SET', KEYS[6], ARGV[3], 'EX', ttl + )lua" MOCAPNET_LAPSE_EXTRA_S R"lua()
return 'ok'
)lua";

// The TTL refresh shared by Touch and Commit (ARGV[1] the id, ttl given).
#define MOCAPNET_REFRESH_LUA                                      \
  "local now = tonumber(redis.call('TIME')[1])\n"                 \
  "for i = 1, 3 do redis.call('EXPIRE', KEYS[i], ttl) end\n"      \
  "redis.call('ZADD', KEYS[4], now + ttl, ARGV[1])\n"             \
  "redis.call('ZADD', KEYS[5], now + ttl, ARGV[1])\n"             \
  "redis.call('EXPIRE', KEYS[5], ttl)\n"                         \
  "redis.call('EXPIRE', KEYS[6], ttl + " MOCAPNET_LAPSE_EXTRA_S ")\n"

// ARGV: id, ttl. Returns next_frame, or -1 without a record.
const char* kTouchScript =
    "local n = redis.call('HGET', KEYS[1], 'next_frame')\n"
    "if not n then return -1 end\n"
    "local ttl = tonumber(ARGV[2])\n" MOCAPNET_REFRESH_LUA
    "return tonumber(n)\n";

// ARGV: id, ttl, first_frame, count, chunk, count inputs, count rows.
// Returns {committed 0/1, next_frame (-1 without a record)}.
const char* kCommitScript =
    "local n = redis.call('HGET', KEYS[1], 'next_frame')\n"
    "if not n then return {0, -1} end\n"
    "n = tonumber(n)\n"
    "if n ~= tonumber(ARGV[3]) then return {0, n} end\n"
    "local count, chunk = tonumber(ARGV[4]), tonumber(ARGV[5])\n"
    "for list = 0, 1 do\n"
    "  local base = 5 + list * count\n"
    "  for i = 1, count, chunk do\n"
    "    redis.call('RPUSH', KEYS[2 + list], unpack(ARGV, base + i, base + math.min(i + chunk - 1, count)))\n"
    "  end\n"
    "end\n"
    "local next = redis.call('HINCRBY', KEYS[1], 'next_frame', count)\n"
    "local ttl = tonumber(ARGV[2])\n" MOCAPNET_REFRESH_LUA
    "return {1, next}\n";

// ARGV: id. Returns 1 if there was a record.
const char* kDeleteScript = R"lua(
local had = redis.call('DEL', KEYS[1])
redis.call('DEL', KEYS[2], KEYS[3], KEYS[6])
redis.call('ZREM', KEYS[4], ARGV[1])
redis.call('ZREM', KEYS[5], ARGV[1])
return had
)lua";

std::string OwnerKey(const std::string& owner) {
  uint64_t hash = 1469598103934665603ull;  // FNV-1a: owner names (key#N, addresses) stay out of key names
  for (unsigned char c : owner) hash = (hash ^ c) * 1099511628211ull;
  char text[40];
  std::snprintf(text, sizeof text, "mocapnet:client:%016llx", static_cast<unsigned long long>(hash));
  return text;
}

std::string SessionKey(const std::string& id, const char* part) { return "mocapnet:session:" + id + ":" + part; }

// The six KEYS of the scripts, as EVAL arguments after the script.
std::vector<std::string> ScriptArgs(const char* script, const std::string& id, const std::string& owner) {
  return {"EVAL",          script, "6", SessionKey(id, "meta"), SessionKey(id, "inputs"), SessionKey(id, "rows"),
          "mocapnet:sessions", OwnerKey(owner), SessionKey(id, "lapse")};
}

std::string ReplyText(const redisReply& r) { return std::string(r.str, r.len); }

constexpr size_t kPersonBytes = sizeof(int32_t) + sizeof(float) * (keypoints::kInputSize + keypoints::kPointCount);

}  // namespace

Result<RedisAddress> ParseRedisUrl(const std::string& url, const std::string& option) {
  const std::string scheme = "redis://";
  auto bad = [&](const std::string& why) {
    return Status::InvalidArgument(option + ": '" + url.substr(0, 200) + "' " + why +
                                   " (expected memory or redis://HOST:PORT[/DB])");
  };
  if (!url.starts_with(scheme)) return bad("is not memory and does not start with redis://");
  std::string rest = url.substr(scheme.size());
  RedisAddress a;
  if (const size_t slash = rest.find('/'); slash != std::string::npos) {
    const std::string db = rest.substr(slash + 1);
    if (db.empty() || db.size() > 2 || db.find_first_not_of("0123456789") != std::string::npos) {
      return bad("has database '" + db + "', not a number 0..99");
    }
    a.db = std::stoi(db);
    rest = rest.substr(0, slash);
  }
  const size_t colon = rest.rfind(':');
  if (colon == std::string::npos || colon == 0) return bad("has no HOST:PORT");
  a.host = rest.substr(0, colon);
  const std::string port = rest.substr(colon + 1);
  if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos ||
      std::stoi(port) < 1 || std::stoi(port) > 65535) {
    return bad("has port '" + port + "', not 1..65535");
  }
  a.port = std::stoi(port);
  return a;
}

std::string EncodeFrameInput(const DetectionFrames& frames, int frame) {
  const std::vector<Keypoints2D>& people = frames.points[frame];
  const int32_t count = static_cast<int32_t>(people.size());
  std::string out(sizeof count + people.size() * kPersonBytes, '\0');
  char* p = out.data();
  std::memcpy(p, &count, sizeof count);
  p += sizeof count;
  for (size_t d = 0; d < people.size(); ++d) {
    const int32_t id = frames.detector_ids[frame][d];
    std::memcpy(p, &id, sizeof id);
    p += sizeof id;
    std::memcpy(p, people[d].xyv.data(), sizeof(float) * people[d].xyv.size());
    p += sizeof(float) * people[d].xyv.size();
    std::memcpy(p, people[d].confidences.data(), sizeof(float) * people[d].confidences.size());
    p += sizeof(float) * people[d].confidences.size();
  }
  return out;
}

Status DecodeFrameInput(const std::string& bytes, const std::string& what, DetectionFrames* out) {
  int32_t count = -1;
  if (bytes.size() >= sizeof count) std::memcpy(&count, bytes.data(), sizeof count);
  if (count < 0 || bytes.size() != sizeof count + static_cast<size_t>(count) * kPersonBytes) {
    return Status::Corrupt(what + ": " + std::to_string(bytes.size()) + " bytes are not a stored frame of people");
  }
  const char* p = bytes.data() + sizeof count;
  std::vector<Keypoints2D> people(count);
  std::vector<int> ids(count);
  for (int d = 0; d < count; ++d) {
    int32_t id = 0;
    std::memcpy(&id, p, sizeof id);
    p += sizeof id;
    ids[d] = id;
    std::memcpy(people[d].xyv.data(), p, sizeof(float) * people[d].xyv.size());
    p += sizeof(float) * people[d].xyv.size();
    std::memcpy(people[d].confidences.data(), p, sizeof(float) * people[d].confidences.size());
    p += sizeof(float) * people[d].confidences.size();
  }
  out->points.push_back(std::move(people));
  out->detector_ids.push_back(std::move(ids));
  out->selected.push_back(-1);  // only stateless requests select; sessions track
  return Status::Ok();
}

struct RedisSessionStore::Connection {
  redisContext* context = nullptr;
  ~Connection() {
    if (context) redisFree(context);
  }
};

RedisSessionStore::RedisSessionStore(RedisAddress address, StoreLimits limits, Metrics* metrics)
    : address_(std::move(address)), limits_(limits), metrics_(metrics) {}

RedisSessionStore::~RedisSessionStore() = default;

std::unique_ptr<RedisSessionStore::Connection> RedisSessionStore::Acquire(bool* reused) {
  {
    MutexLock lock(&mutex_);
    if (!idle_.empty()) {
      std::unique_ptr<Connection> c = std::move(idle_.back());
      idle_.pop_back();
      *reused = true;
      return c;
    }
  }
  *reused = false;
  auto c = std::make_unique<Connection>();
  c->context = redisConnectWithTimeout(address_.host.c_str(), address_.port, kConnectTimeout);
  if (c->context && !c->context->err) redisSetTimeout(c->context, kCommandTimeout);
  return c;
}

void RedisSessionStore::Release(std::unique_ptr<Connection> connection) {
  MutexLock lock(&mutex_);
  idle_.push_back(std::move(connection));
}

void RedisSessionStore::DropIdle() {
  std::vector<std::unique_ptr<Connection>> dead;
  MutexLock lock(&mutex_);
  dead.swap(idle_);
}

Result<std::shared_ptr<redisReply>> RedisSessionStore::RunOnce(const std::vector<std::string>& argv, bool* reused) {
  std::unique_ptr<Connection> c = Acquire(reused);
  const std::string where = "session store redis://" + address_.host + ":" + std::to_string(address_.port);
  if (!c->context || c->context->err) {
    return Status::IoError(where + ": cannot connect: " + (c->context ? c->context->errstr : "out of memory"));
  }
  if (!*reused && address_.db != 0) {
    redisReply* selected = static_cast<redisReply*>(redisCommand(c->context, "SELECT %d", address_.db));
    const bool ok = selected && selected->type == REDIS_REPLY_STATUS;
    if (selected) freeReplyObject(selected);
    if (!ok) return Status::IoError(where + ": SELECT " + std::to_string(address_.db) + " failed");
  }
  std::vector<const char*> args;
  std::vector<size_t> lengths;
  for (const std::string& a : argv) {
    args.push_back(a.data());
    lengths.push_back(a.size());
  }
  redisReply* raw = static_cast<redisReply*>(
      redisCommandArgv(c->context, static_cast<int>(args.size()), args.data(), lengths.data()));
  if (!raw) return Status::IoError(where + ": " + (c->context->err ? c->context->errstr : "no reply"));
  std::shared_ptr<redisReply> reply(raw, freeReplyObject);
  Release(std::move(c));
  if (reply->type == REDIS_REPLY_ERROR) return Status::IoError(where + ": " + argv[0] + ": " + ReplyText(*reply));
  return reply;
}

Result<std::shared_ptr<redisReply>> RedisSessionStore::Run(const char* op, const std::vector<std::string>& argv,
                                                           bool idempotent) {
  const auto start = std::chrono::steady_clock::now();
  bool reused = false;
  Result<std::shared_ptr<redisReply>> reply = RunOnce(argv, &reused);
  if (!reply.ok()) {
    DropIdle();
    // A pooled connection from before a Redis restart fails once; a fresh one may not.
    if (idempotent && reused) reply = RunOnce(argv, &reused);
  }
  metrics_->ObserveStore(op, Seconds(std::chrono::steady_clock::now() - start).count(), reply.ok());
  return reply;
}

Status RedisSessionStore::Create(const std::string& id, const std::string& settings, const std::string& owner) {
  std::vector<std::string> argv = ScriptArgs(kCreateScript, id, owner);
  argv.insert(argv.end(), {id, settings, owner, std::to_string(limits_.ttl.count()),
                           std::to_string(limits_.max_sessions), std::to_string(limits_.max_per_client)});
  // Not retried: a create that ran before its reply was lost would then say "taken".
  Result<std::shared_ptr<redisReply>> reply = Run("create", argv, false);
  if (!reply.ok()) return reply.status();
  const std::string answer = (*reply)->type == REDIS_REPLY_STATUS || (*reply)->type == REDIS_REPLY_STRING
                                 ? ReplyText(**reply) : "";
  if (answer == "ok") return Status::Ok();
  if (answer == "taken") return Status::InvalidArgument("session id " + id + " is already in use");
  if (answer == "full") {
    return Status::Unavailable("too many open sessions in the session store (the limit is " +
                               std::to_string(limits_.max_sessions) + "); close one or retry later");
  }
  if (answer == "client_full") {
    return Status::ResourceExhausted("client " + owner + " has " + std::to_string(limits_.max_per_client) +
                                     " sessions open, its limit; close one first");
  }
  return Status::IoError("session store: the create script answered '" + answer + "'");
}

Result<std::optional<RedisSessionStore::Record>> RedisSessionStore::Load(const std::string& id) {
  Result<std::shared_ptr<redisReply>> reply =
      Run("load", {"HMGET", SessionKey(id, "meta"), "settings", "owner", "next_frame"}, true);
  if (!reply.ok()) return reply.status();
  const redisReply& r = **reply;
  if (r.type != REDIS_REPLY_ARRAY || r.elements != 3) {
    return Status::Corrupt("session store: HMGET of session " + id + " did not answer 3 fields");
  }
  if (r.element[0]->type == REDIS_REPLY_NIL) return std::optional<Record>();
  for (size_t i = 0; i < 3; ++i) {
    if (r.element[i]->type != REDIS_REPLY_STRING) {
      return Status::Corrupt("session store: session " + id + " lacks field " +
                             std::string(i == 0 ? "settings" : i == 1 ? "owner" : "next_frame"));
    }
  }
  Record record{ReplyText(*r.element[0]), ReplyText(*r.element[1]), std::atoi(r.element[2]->str)};
  return std::optional<Record>(std::move(record));
}

Result<bool> RedisSessionStore::Lapsed(const std::string& id, const std::string& owner) {
  Result<std::shared_ptr<redisReply>> reply = Run("lapsed", {"GET", SessionKey(id, "lapse")}, true);
  if (!reply.ok()) return reply.status();
  const redisReply& r = **reply;
  if (r.type == REDIS_REPLY_NIL) return false;
  if (r.type != REDIS_REPLY_STRING) return Status::Corrupt("session store: " + SessionKey(id, "lapse") + " is not a string");
  return owner.empty() || ReplyText(r) == owner;
}

Result<int> RedisSessionStore::Touch(const std::string& id, const std::string& owner) {
  std::vector<std::string> argv = ScriptArgs(kTouchScript, id, owner);
  argv.insert(argv.end(), {id, std::to_string(limits_.ttl.count())});
  Result<std::shared_ptr<redisReply>> reply = Run("touch", argv, true);
  if (!reply.ok()) return reply.status();
  if ((*reply)->type != REDIS_REPLY_INTEGER) return Status::Corrupt("session store: touch of " + id + " answered no number");
  return static_cast<int>((*reply)->integer);
}

Status RedisSessionStore::Frames(const std::string& id, int from, int to, std::vector<std::string>* inputs,
                                 std::vector<std::string>* rows) {
  for (auto [list, out] : {std::pair{":inputs", inputs}, std::pair{":rows", rows}}) {
    Result<std::shared_ptr<redisReply>> reply = Run(
        "frames", {"LRANGE", "mocapnet:session:" + id + list, std::to_string(from), std::to_string(to - 1)}, true);
    if (!reply.ok()) return reply.status();
    const redisReply& r = **reply;
    if (r.type != REDIS_REPLY_ARRAY || r.elements != static_cast<size_t>(to - from)) {
      return Status::NotFound("session " + id + ": frames " + std::to_string(from) + ".." + std::to_string(to - 1) +
                              " are no longer in the session store");
    }
    out->clear();
    for (size_t i = 0; i < r.elements; ++i) out->push_back(ReplyText(*r.element[i]));
  }
  return Status::Ok();
}

Result<RedisSessionStore::CommitOutcome> RedisSessionStore::Commit(const std::string& id, const std::string& owner,
                                                                   int first_frame,
                                                                   const std::vector<std::string>& inputs,
                                                                   const std::vector<std::string>& rows) {
  std::vector<std::string> argv = ScriptArgs(kCommitScript, id, owner);
  argv.insert(argv.end(), {id, std::to_string(limits_.ttl.count()), std::to_string(first_frame),
                           std::to_string(inputs.size()), std::to_string(kPushChunk)});
  argv.insert(argv.end(), inputs.begin(), inputs.end());
  argv.insert(argv.end(), rows.begin(), rows.end());
  // Not retried: the caller cannot tell a lost reply from a refusal, so it rebuilds instead.
  Result<std::shared_ptr<redisReply>> reply = Run("commit", argv, false);
  if (!reply.ok()) return reply.status();
  const redisReply& r = **reply;
  if (r.type != REDIS_REPLY_ARRAY || r.elements != 2 || r.element[0]->type != REDIS_REPLY_INTEGER ||
      r.element[1]->type != REDIS_REPLY_INTEGER) {
    return Status::Corrupt("session store: the commit script of " + id + " answered no pair of numbers");
  }
  return CommitOutcome{r.element[0]->integer == 1, static_cast<int>(r.element[1]->integer)};
}

Result<bool> RedisSessionStore::Delete(const std::string& id, const std::string& owner) {
  std::vector<std::string> argv = ScriptArgs(kDeleteScript, id, owner);
  argv.push_back(id);
  Result<std::shared_ptr<redisReply>> reply = Run("delete", argv, true);
  if (!reply.ok()) return reply.status();
  return (*reply)->type == REDIS_REPLY_INTEGER && (*reply)->integer == 1;
}

bool RedisSessionStore::Ping() {
  Result<std::shared_ptr<redisReply>> reply = Run("ping", {"PING"}, true);
  return reply.ok() && (*reply)->type == REDIS_REPLY_STATUS;
}

}  // namespace mocapnet::server
