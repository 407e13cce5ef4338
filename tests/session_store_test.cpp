// Sessions in the shared Redis store (--session-store redis://...), against
// real processes: Debian's redis-server started here on a free loopback
// port without persistence, and mocapnet-server replicas. A session must
// continue on any replica, equal byte for byte to one uninterrupted
// memory-store server's, survive the loss of its replica, and an outage of
// Redis must be answered (503, /readyz) and recovered from. Skipped only
// where /usr/bin/redis-server is missing. Every wait is bounded.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <hiredis.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <future>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>
#include <zmq.hpp>
#include <zmq_addon.hpp>

#include <httplib.h>

#include "loopback_port.h"
#include "server_process.h"

namespace {

namespace fs = std::filesystem;
using mocapnet::test_support::ServerProcess;
using nlohmann::json;

const std::string kRedis = "/usr/bin/redis-server";
const std::string kSource = MOCAPNET_SOURCE_DIR;

// Debian's redis-server on `port`, in memory only; stopped by the destructor.
class RedisProcess {
 public:
  explicit RedisProcess(int port) : port_(port) { Start(); }
  ~RedisProcess() { Stop(); }
  void Start() {
    // Everything the child needs is made before fork: between fork and exec
    // a child of a threaded process may only make async-signal-safe calls
    // (malloc could wait forever on a lock another thread held).
    const std::string port = std::to_string(port_);
    pid_ = fork();
    if (pid_ == 0) {
      const int quiet = open("/dev/null", O_WRONLY);  // its start-up banner and warnings
      dup2(quiet, STDOUT_FILENO);
      execl(kRedis.c_str(), kRedis.c_str(), "--port", port.c_str(), "--bind", "127.0.0.1", "--save", "",
            "--appendonly", "no", "--loglevel", "warning", static_cast<char*>(nullptr));
      _exit(127);
    }
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (std::chrono::steady_clock::now() < deadline && !Answers()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_TRUE(Answers()) << "redis-server did not answer PING on port " << port_ << " within 10 s";
  }
  void Stop() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  bool Answers() const {
    const timeval timeout{0, 200000};
    redisContext* c = redisConnectWithTimeout("127.0.0.1", port_, timeout);
    bool ok = false;
    if (c && !c->err) {
      redisReply* r = static_cast<redisReply*>(redisCommand(c, "PING"));
      ok = r && r->type == REDIS_REPLY_STATUS;
      if (r) freeReplyObject(r);
    }
    if (c) redisFree(c);
    return ok;
  }
  std::string url() const { return "redis://127.0.0.1:" + std::to_string(port_); }
  // Runs one command (each word an argument) and returns the reply as text
  // (an integer's digits, a string, an error's message), or "" without Redis.
  std::string Command(const std::vector<std::string>& words) const {
    const timeval timeout{1, 0};
    redisContext* c = redisConnectWithTimeout("127.0.0.1", port_, timeout);
    std::string out;
    if (c && !c->err) {
      std::vector<const char*> argv;
      std::vector<size_t> lengths;
      for (const std::string& w : words) {
        argv.push_back(w.data());
        lengths.push_back(w.size());
      }
      redisReply* r =
          static_cast<redisReply*>(redisCommandArgv(c, static_cast<int>(argv.size()), argv.data(), lengths.data()));
      if (r && r->type == REDIS_REPLY_INTEGER) out = std::to_string(r->integer);
      else if (r && r->str) out.assign(r->str, r->len);
      if (r) freeReplyObject(r);
    }
    if (c) redisFree(c);
    return out;
  }
  // How many of `keys` exist now (EXISTS), or -1 if Redis does not answer.
  long long Exists(const std::vector<std::string>& keys) const {
    const timeval timeout{1, 0};
    redisContext* c = redisConnectWithTimeout("127.0.0.1", port_, timeout);
    long long n = -1;
    if (c && !c->err) {
      std::vector<const char*> argv = {"EXISTS"};
      for (const std::string& k : keys) argv.push_back(k.c_str());
      redisReply* r = static_cast<redisReply*>(redisCommandArgv(c, static_cast<int>(argv.size()), argv.data(), nullptr));
      if (r && r->type == REDIS_REPLY_INTEGER) n = r->integer;
      if (r) freeReplyObject(r);
    }
    if (c) redisFree(c);
    return n;
  }

 private:
  int port_;
  pid_t pid_ = -1;
};

// One model only (lambda 1.0, the default) so that replicas start quickly:
// a folder of links to the shipped files, removed at exit.
struct TestModelsDir {
  fs::path path = fs::temp_directory_path() / ("mocapnet-store-models-" + std::to_string(getpid()));
  TestModelsDir() {
    fs::create_directories(path);
    fs::create_symlink(kSource + "/models/lambda-1.0", path / "lambda-1.0");
    fs::create_symlink(kSource + "/models/channel-limits.json", path / "channel-limits.json");
  }
  ~TestModelsDir() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
};
std::string TestModels() {
  static const TestModelsDir dir;
  return dir.path.string();
}

// A mocapnet-server process; `store` is "memory" or a redis:// URL.
class Replica {
 public:
  explicit Replica(const std::string& store, const std::string& idle_seconds = "300")
      : process_({"--models", TestModels(), "--http", "127.0.0.1:0", "--zmq", "tcp://127.0.0.1:0", "--log-json",
                  "--threads", "8", "--zmq-threads", "2", "--compute-threads", "1", "--session-store", store,
                  "--session-idle", idle_seconds}) {}
  // Waits for it to listen (call once, after starting several at once).
  void WaitUntilListening() {
    const json listening = process_.WaitForEvent("listening", 60);
    port_ = ServerProcess::HttpPort(listening);
    zmq_ = listening.value("zmq", "");
    ASSERT_GT(port_, 0) << "no HTTP port in " << listening.dump();
    process_.ReadLogInBackground();
  }
  int port() const { return port_; }
  const std::string& zmq() const { return zmq_; }
  ServerProcess& process() { return process_; }

 private:
  ServerProcess process_;
  int port_ = 0;
  std::string zmq_;
};

struct Answer {
  int status = 0;
  json body;
  std::string text, retry_after;
};

Answer Call(int port, const std::string& method, const std::string& path, const json& body = nullptr) {
  httplib::Client client("127.0.0.1", port);
  client.set_connection_timeout(5);
  client.set_read_timeout(30);
  httplib::Result r = method == "GET"    ? client.Get(path.c_str())
                      : method == "DELETE" ? client.Delete(path.c_str())
                                           : client.Post(path.c_str(), body.dump(), "application/json");
  Answer a;
  if (!r) {
    ADD_FAILURE() << method << " " << path << " on port " << port << ": " << httplib::to_string(r.error());
    return a;
  }
  a.status = r->status;
  a.text = r->body;
  a.retry_after = r->get_header_value("Retry-After");
  if (r->get_header_value("Content-Type") == "application/json") a.body = json::parse(r->body, nullptr, false);
  return a;
}

// A ZeroMQ request and its reply, bounded.
json ZmqCall(const std::string& endpoint, const json& request) {
  zmq::context_t context;
  zmq::socket_t socket(context, zmq::socket_type::dealer);
  socket.set(zmq::sockopt::linger, 0);
  socket.set(zmq::sockopt::rcvtimeo, 30000);
  socket.connect(endpoint);
  socket.send(zmq::buffer(request.dump()), zmq::send_flags::none);
  std::vector<zmq::message_t> parts;
  if (!zmq::recv_multipart(socket, std::back_inserter(parts)) || parts.empty()) {
    ADD_FAILURE() << "no ZeroMQ reply from " << endpoint;
    return json();
  }
  return json::parse(parts.back().to_string());
}

// The bundled walk (120 BODY25 + hands frames of a 1920 x 1080 video).
const json& Walk() {
  static const json frames = [] {
    std::ifstream in(kSource + "/proto/examples/walk-request.json");
    return json::parse(in)["frames"];
  }();
  return frames;
}
json Part(int first, int count) {
  json part = json::array();
  for (int f = first; f < first + count; ++f) part.push_back(Walk()[f]);
  return {{"first_frame", first}, {"frames", part}};
}
const json kOpen = {{"width", 1920}, {"height", 1080}, {"fps", 30}};

// The BVH one memory-store server gives for the walk's first `frames`
// frames appended in one session without interruption.
std::string ReferenceBvh(Replica& memory, int frames) {
  const std::string id = Call(memory.port(), "POST", "/v1/sessions", kOpen).body.value("session", "");
  EXPECT_EQ(Call(memory.port(), "POST", "/v1/sessions/" + id + "/frames", Part(0, frames)).status, 200);
  return Call(memory.port(), "GET", "/v1/sessions/" + id + "/bvh").text;
}

class SharedSessionStore : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kRedis)) GTEST_SKIP() << kRedis << " is not installed (Debian's redis-server)";
    redis_ = std::make_unique<RedisProcess>(mocapnet::test_support::UnusedLoopbackPort());
  }
  std::unique_ptr<RedisProcess> redis_;
};

TEST_F(SharedSessionStore, AKilledReplicasSessionContinuesOnAnotherByteForByteAndOutlivesItsRestart) {
  Replica a(redis_->url()), b(redis_->url()), memory("memory");
  for (Replica* r : {&a, &b, &memory}) r->WaitUntilListening();
  const std::string reference = ReferenceBvh(memory, 120);

  const Answer opened = Call(a.port(), "POST", "/v1/sessions", kOpen);
  ASSERT_EQ(opened.status, 201) << opened.text;
  const std::string id = opened.body["session"];
  for (int first = 0; first < 60; first += 20) {
    ASSERT_EQ(Call(a.port(), "POST", "/v1/sessions/" + id + "/frames", Part(first, 20)).status, 200);
  }
  ASSERT_EQ(a.process().StopWith(SIGKILL, 10), -1);  // killed, not exited

  // The rest on B: HTTP, then ZeroMQ (the same Service behind both fronts).
  const Answer third = Call(b.port(), "POST", "/v1/sessions/" + id + "/frames", Part(60, 30));
  ASSERT_EQ(third.status, 200) << third.text;
  EXPECT_EQ(third.body["first_frame"], 60);
  json last = Part(90, 30);
  last["op"] = "session.append";
  last["session"] = id;
  const json appended = ZmqCall(b.zmq(), last);
  ASSERT_EQ(appended["status"], 200) << appended.dump().substr(0, 300);
  EXPECT_EQ(appended["total_frames"], 120);
  EXPECT_EQ(Call(b.port(), "GET", "/v1/sessions/" + id + "/bvh").text, reference);

  // B restarted: nothing of the session is in its memory, all of it in Redis.
  ASSERT_EQ(b.process().StopWith(SIGTERM, 30), 0);
  Replica restarted(redis_->url());
  restarted.WaitUntilListening();
  EXPECT_EQ(Call(restarted.port(), "GET", "/v1/sessions/" + id + "/bvh").text, reference);
  const Answer closed = Call(restarted.port(), "DELETE", "/v1/sessions/" + id);
  EXPECT_EQ(closed.status, 200) << closed.text;
  EXPECT_EQ(closed.body["frames"], 120);
  EXPECT_EQ(Call(restarted.port(), "GET", "/v1/sessions/" + id + "/bvh").status, 404);
}

TEST_F(SharedSessionStore, TwoReplicasAppendingNumberedPartsAtOnceKeepEveryFrameOnceInOrder) {
  Replica a(redis_->url()), b(redis_->url()), memory("memory");
  for (Replica* r : {&a, &b, &memory}) r->WaitUntilListening();
  const std::string reference = ReferenceBvh(memory, 120);
  const std::string id = Call(a.port(), "POST", "/v1/sessions", kOpen).body.value("session", "");
  ASSERT_FALSE(id.empty());
  // 12 parts of 10 frames: the even ones to A, the odd ones to B, both
  // clients sending at once; each part waits on its replica for the one
  // before it, appended on the other.
  auto send = [&](int port, int parity) {
    std::vector<int> statuses;
    for (int part = parity; part < 12; part += 2) {
      statuses.push_back(Call(port, "POST", "/v1/sessions/" + id + "/frames", Part(10 * part, 10)).status);
    }
    return statuses;
  };
  auto even = std::async(std::launch::async, send, a.port(), 0);
  auto odd = std::async(std::launch::async, send, b.port(), 1);
  EXPECT_EQ(even.get(), std::vector<int>(6, 200));
  EXPECT_EQ(odd.get(), std::vector<int>(6, 200));
  EXPECT_EQ(Call(b.port(), "GET", "/v1/sessions/" + id + "/bvh").text, reference);
  EXPECT_EQ(Call(a.port(), "GET", "/v1/sessions/" + id + "/bvh").text, reference);

  // One more part sent to both at once: applied once, the other told so.
  const std::string second = Call(b.port(), "POST", "/v1/sessions", kOpen).body.value("session", "");
  auto on_a = std::async(std::launch::async, [&] { return Call(a.port(), "POST", "/v1/sessions/" + second + "/frames", Part(0, 10)); });
  auto on_b = std::async(std::launch::async, [&] { return Call(b.port(), "POST", "/v1/sessions/" + second + "/frames", Part(0, 10)); });
  const Answer x = on_a.get(), y = on_b.get();
  EXPECT_EQ(std::multiset<int>({x.status, y.status}), std::multiset<int>({200, 409})) << x.text << "\n" << y.text;
  const Answer& refused = x.status == 409 ? x : y;
  EXPECT_EQ(refused.body["error"]["code"], "already_appended") << refused.text;
  EXPECT_EQ(Call(a.port(), "GET", "/v1/sessions/" + second + "/people").body["frames"], 10);
}

TEST_F(SharedSessionStore, SessionsOfEverySettingContinueOnAnotherReplicaByteForByte) {
  Replica a(redis_->url()), b(redis_->url()), memory("memory");
  for (Replica* r : {&a, &b, &memory}) r->WaitUntilListening();
  // Offline smoothing and the floor need the whole sequence; "all" tracks
  // every person; refinement carries each frame's fit to the next;
  // estimated proportions need every frame's keypoints.
  const json settings[] = {
      {{"temporal", {{"filter", "offline"}}}, {"floor", true}},
      {{"people", "all"}},
      {{"refine", true}, {"camera", {{"fov", 50}}}},
      // The performer's segment lengths: estimated from every frame at the end, or given.
      {{"refine", true}, {"proportions", "auto"}},
      {{"refine", true}, {"proportions", {1.1, 1, 1, 1, 0.95, 1, 1.05, 1}}},
  };
  for (json open : settings) {
    SCOPED_TRACE(open.dump());
    open.update(kOpen);
    // Frames 0..49 in appends of `part` on one replica, 50..89 on the other
    // (which replays 0..49 in one piece first, checking every row).
    auto session_on = [&](int first_port, int second_port, int part) {
      const std::string id = Call(first_port, "POST", "/v1/sessions", open).body.value("session", "");
      for (int first = 0; first < 50; first += part) {
        EXPECT_EQ(Call(first_port, "POST", "/v1/sessions/" + id + "/frames", Part(first, part)).status, 200);
      }
      const Answer rest = Call(second_port, "POST", "/v1/sessions/" + id + "/frames", Part(50, 40));
      EXPECT_EQ(rest.status, 200) << rest.text.substr(0, 300);
      const json people = Call(second_port, "GET", "/v1/sessions/" + id + "/people").body;
      std::string path = "/v1/sessions/" + id + "/bvh";
      if (open.contains("people")) path += "?person=" + std::to_string(people["people"].at(0)["person"].get<int>());
      json listed = people["people"];
      return std::pair{Call(second_port, "GET", path).text, listed};
    };
    const auto [shared_bvh, shared_people] = session_on(a.port(), b.port(), 10);
    const auto [memory_bvh, memory_people] = session_on(memory.port(), memory.port(), 50);
    EXPECT_EQ(shared_bvh, memory_bvh);
    EXPECT_EQ(shared_people, memory_people);
    EXPECT_NE(shared_bvh.find("MOTION"), std::string::npos);
  }
  // B replayed A's 50 frames of each session (and checked their rows).
  EXPECT_NE(Call(b.port(), "GET", "/metrics").text.find("mocapnet_session_replayed_frames_total 250\n"),
            std::string::npos);
}

TEST_F(SharedSessionStore, AnIdleSessionExpiresInRedisIsAnswered410AndDeleteRemovesEveryKey) {
  Replica a(redis_->url(), "1");  // --session-idle 1: the TTL of every key
  a.WaitUntilListening();
  auto keys = [](const std::string& id) {
    const std::string prefix = "mocapnet:session:" + id;
    return std::vector<std::string>{prefix + ":meta", prefix + ":inputs", prefix + ":rows"};
  };
  const std::string idle = Call(a.port(), "POST", "/v1/sessions", kOpen).body.value("session", "");
  ASSERT_EQ(Call(a.port(), "POST", "/v1/sessions/" + idle + "/frames", Part(0, 5)).status, 200);
  EXPECT_EQ(redis_->Exists(keys(idle)), 3);
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  EXPECT_EQ(redis_->Exists(keys(idle)), 0);  // Redis expired them
  EXPECT_EQ(redis_->Exists({"mocapnet:session:" + idle + ":lapse"}), 1);
  const Answer expired = Call(a.port(), "GET", "/v1/sessions/" + idle + "/bvh");
  EXPECT_EQ(expired.status, 410) << expired.text;  // as the in-memory store answers
  EXPECT_EQ(expired.body["error"]["code"], "session_expired");
  const Answer never = Call(a.port(), "GET", "/v1/sessions/0123456789abcdef0123456789abcdef/bvh");
  EXPECT_EQ(never.status, 404) << never.text;
  EXPECT_EQ(never.body["error"]["code"], "unknown_session");

  const std::string closed = Call(a.port(), "POST", "/v1/sessions", kOpen).body.value("session", "");
  ASSERT_EQ(Call(a.port(), "POST", "/v1/sessions/" + closed + "/frames", Part(0, 5)).status, 200);
  EXPECT_EQ(Call(a.port(), "DELETE", "/v1/sessions/" + closed).status, 200);
  EXPECT_EQ(redis_->Exists(keys(closed)), 0);
  EXPECT_EQ(redis_->Exists({"mocapnet:session:" + closed + ":lapse"}), 0);
  EXPECT_EQ(Call(a.port(), "DELETE", "/v1/sessions/" + closed).status, 404);  // closed: unknown, not expired
}

TEST_F(SharedSessionStore, AStoredFrameThatDoesNotReplayToItsRowIsRefusedNotServed) {
  Replica a(redis_->url());
  a.WaitUntilListening();
  const std::string id = Call(a.port(), "POST", "/v1/sessions", kOpen).body.value("session", "");
  ASSERT_EQ(Call(a.port(), "POST", "/v1/sessions/" + id + "/frames", Part(0, 3)).status, 200);
  const std::string prefix = "mocapnet:session:" + id;
  // Another writer's frame 3: frame 0's input with a row it does not give
  // (as a replica with other models would have stored).
  const std::string input = redis_->Command({"LINDEX", prefix + ":inputs", "0"});
  ASSERT_FALSE(input.empty());
  redis_->Command({"RPUSH", prefix + ":inputs", input});
  redis_->Command({"RPUSH", prefix + ":rows", R"({"result":"ok","row":[0]})"});
  EXPECT_EQ(redis_->Command({"HINCRBY", prefix + ":meta", "next_frame", "1"}), "4");
  const Answer refused = Call(a.port(), "GET", "/v1/sessions/" + id + "/bvh");
  EXPECT_EQ(refused.status, 500) << refused.text.substr(0, 300);
  EXPECT_NE(refused.text.find("frame 3: replayed here it gives another result"), std::string::npos) << refused.text;
  // And an input that is not a frame of people.
  redis_->Command({"LSET", prefix + ":inputs", "3", "not a frame"});
  const Answer corrupt = Call(a.port(), "GET", "/v1/sessions/" + id + "/bvh");
  EXPECT_EQ(corrupt.status, 500) << corrupt.text.substr(0, 300);
  EXPECT_NE(corrupt.text.find("session " + id + " frame 3: 11 bytes are not a stored frame"), std::string::npos)
      << corrupt.text;
  EXPECT_EQ(Call(a.port(), "GET", "/healthz").status, 200);
}

TEST_F(SharedSessionStore, AnOutageIsAnswered503AndTheServerRecoversWhenRedisReturnsEmpty) {
  Replica a(redis_->url());
  a.WaitUntilListening();
  const std::string id = Call(a.port(), "POST", "/v1/sessions", kOpen).body.value("session", "");
  ASSERT_EQ(Call(a.port(), "POST", "/v1/sessions/" + id + "/frames", Part(0, 10)).status, 200);

  redis_->Stop();
  for (const Answer& refused : {Call(a.port(), "POST", "/v1/sessions/" + id + "/frames", Part(10, 10)),
                                Call(a.port(), "POST", "/v1/sessions", kOpen)}) {
    EXPECT_EQ(refused.status, 503) << refused.text;
    EXPECT_EQ(refused.body["error"]["code"], "session_store_unavailable") << refused.text;
    EXPECT_EQ(refused.retry_after, "1");
    EXPECT_NE(refused.body["error"]["message"].get<std::string>().find(redis_->url().substr(8)), std::string::npos)
        << refused.text;  // names the store
  }
  EXPECT_EQ(Call(a.port(), "GET", "/readyz").status, 503);
  EXPECT_EQ(Call(a.port(), "GET", "/healthz").status, 200);  // alive, only not ready

  // Back, but empty (no persistence): the session is gone, and said so.
  redis_->Start();
  EXPECT_EQ(Call(a.port(), "GET", "/readyz").status, 200);
  const Answer gone = Call(a.port(), "POST", "/v1/sessions/" + id + "/frames", Part(10, 10));
  EXPECT_EQ(gone.status, 404) << gone.text;
  EXPECT_EQ(gone.body["error"]["code"], "unknown_session");
  EXPECT_NE(gone.text.find("session store"), std::string::npos) << gone.text;
  const std::string fresh = Call(a.port(), "POST", "/v1/sessions", kOpen).body.value("session", "");
  EXPECT_EQ(Call(a.port(), "POST", "/v1/sessions/" + fresh + "/frames", Part(0, 10)).status, 200);
  // The outage is in the metrics.
  const std::string metrics = Call(a.port(), "GET", "/metrics").text;
  EXPECT_NE(metrics.find("mocapnet_session_store_errors_total{op=\"touch\"}"), std::string::npos);
  EXPECT_NE(metrics.find("mocapnet_session_store_seconds_count{op=\"commit\"}"), std::string::npos);
}

}  // namespace
