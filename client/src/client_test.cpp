// End-to-end tests of the client against a real server on loopback
// ephemeral ports (started in-process), and of mocapnet-client against the
// local `mocapnet convert` on the same synthesized input.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "mocapnet/bvh.h"
#include "mocapnet/client/connection.h"
#include "mocapnet/client/loadtest.h"
#include "mocapnet/client/remote.h"
#include "mocapnet/client/session.h"
#include "mocapnet/proto/operations.h"
#include "mocapnet/server/server.h"
#include "mocapnet/tracking.h"
#include "crowd_file.h"
#include "loopback_port.h"
#include "run_command.h"
#include "test_clients.h"  // last: it includes httplib.h, which must follow every Eigen header

namespace mocapnet::client {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using test_support::CommandResult;

CommandResult RunBinary(const std::string& binary, const std::string& args) {
  return test_support::RunCommand(binary + " " + args);
}

CommandResult Client(const std::string& args) { return RunBinary(MOCAPNET_CLIENT_BIN, args); }

std::string FileText(const std::string& path) {
  Result<std::string> text = ReadWholeFile(path);
  return text.ok() ? *text : "(missing " + path + ")";
}


std::unique_ptr<server::Server> StartServer() {
  server::ServerOptions o = server::testing::TestOptions();
  // Pipelined appends overtake each other; on a loaded CI machine an earlier
  // one can lag by more than the default 2 s.
  o.reorder_wait = std::chrono::seconds(20);
  return server::testing::StartServer(o);
}

std::string HttpUrl(const server::Server& s) { return "http://127.0.0.1:" + std::to_string(s.http_port()); }

Endpoint EndpointOf(const std::string& url) {
  Result<Endpoint> e = ParseEndpoint(url);
  EXPECT_TRUE(e.ok()) << e.status().message();
  return *e;
}

// The motion lines of a BVH text (after "Frame Time:").
std::vector<std::string> MotionLines(const std::string& bvh) {
  std::vector<std::string> lines;
  size_t at = bvh.find("Frame Time:");
  if (at == std::string::npos) return lines;
  at = bvh.find('\n', at) + 1;
  while (at < bvh.size()) {
    const size_t end = bvh.find('\n', at);
    lines.push_back(bvh.substr(at, end - at));
    at = end == std::string::npos ? bvh.size() : end + 1;
  }
  return lines;
}

// A server and synthesized keypoints (a noisy walk seen by one camera) with
// their local conversion, shared by the tests.
class ClientTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = StartServer().release();
    dir_ = new fs::path(fs::temp_directory_path() / ("mocapnet_client_" + std::to_string(getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    for (const auto& [name, count] : {std::pair<std::string, int>{"kp40", 40}, {"kp300", 300}}) {
      const CommandResult synth = RunBinary(MOCAPNET_BIN, "synth --procedural 120 --count " + std::to_string(count) +
                                                        " --sequence --noisy -o " + Path(name));
      ASSERT_EQ(synth.exit_code, 0) << synth.output;
    }
    // Three performers apart, as a detector without identities sees them (offline/scenes.h).
    const CommandResult scene = RunBinary(MOCAPNET_BIN, "synth --procedural 120 --count 40 --scene apart --people 3 -o " +
                                                        Path("scene40"));
    ASSERT_EQ(scene.exit_code, 0) << scene.output;
  }
  static void TearDownTestSuite() {
    delete server_;
    fs::remove_all(*dir_);
    delete dir_;
  }
  static std::string Path(const std::string& name) { return (*dir_ / name).string(); }

  // `mocapnet convert` of input `kp` at `fps` with model `lambda`: the BVH text.
  // What `mocapnet convert` writes; streams are compared with its causal filter (live).
  // Streams are compared with refinement off (mocapnet-client stream's default).
  static std::string LocalBvh(const std::string& kp, const std::string& lambda, const std::string& fps = "30",
                              const std::string& filter = "offline", const std::string& refine = "on",
                              const std::string& fov = "60") {
    const std::string out = Path(kp + "-local-" + lambda + "-" + fps + "-" + filter + "-" + refine + "-" + fov + ".bvh");
    // The floor as each client command asks by default: convert (offline) like mocapnet convert, on; stream (causal), off.
    const std::string floor = filter == "causal" ? "off" : "on";
    // Each with its own default proportions: the client's convert asks the
    // server for "auto" as mocapnet convert does; with refinement off there are none.
    if (!fs::exists(out)) {
      const CommandResult r = RunBinary(MOCAPNET_BIN, "convert --quiet --from " + Path(kp) + " --size 1920 1080 --models " +
                                                    MOCAPNET_SOURCE_DIR "/models --lambda " + lambda + " --fps " + fps + " --filter " + filter +
                                                    " --refine " + refine + " --fov " + fov + " --floor " + floor + " -o " + out);
      EXPECT_EQ(r.exit_code, 0) << r.output;
    }
    return FileText(out);
  }

  static std::vector<SentFrame> Frames(const std::string& kp) {
    Result<std::vector<SentFrame>> f = ReadFramesToSend({Path(kp), 1920, 1080});
    EXPECT_TRUE(f.ok()) << f.status().message();
    return f.ok() ? *f : std::vector<SentFrame>{};
  }

  static server::Server* server_;
  static fs::path* dir_;
};
server::Server* ClientTest::server_ = nullptr;
fs::path* ClientTest::dir_ = nullptr;

TEST_F(ClientTest, ConvertOverBothProtocolsEqualsLocalConversionByteForByte) {
  for (const std::string& url : {HttpUrl(*server_), server_->zmq_endpoint()}) {
    for (const std::string lambda : {"1.0", "2.0"}) {
      const std::string out = Path("remote.bvh");
      const CommandResult r = Client("convert --server " + url + " --from " + Path("kp40") +
                                     " --size 1920 1080 --lambda " + lambda + " --batch 7 --depth 3 -o " + out);
      ASSERT_EQ(r.exit_code, 0) << r.output;
      EXPECT_NE(r.output.find("40 frames (+ T-pose) converted by " + url), std::string::npos) << r.output;
      const std::string local = LocalBvh("kp40", lambda);
      ASSERT_FALSE(local.empty());
      EXPECT_TRUE(FileText(out) == local) << url << " lambda " << lambda << " differs from mocapnet convert";
      fs::remove(out);
    }
  }
}

TEST_F(ClientTest, ConvertOfSeveralPeopleFollowsTheMainPerformerAsLocalConversionDoes) {
  // Every person of every frame goes to the server, which tracks them as
  // `mocapnet convert` does: choosing the most confident person frame by
  // frame instead would switch between these performers.
  const std::vector<SentFrame> frames = Frames("scene40");
  ASSERT_EQ(frames.size(), 40u);
  EXPECT_EQ(frames[0].size(), 3u) << "each frame sends all its people";
  const std::string local = LocalBvh("scene40", "1.0", "30", "offline", "off");
  for (const std::string& url : {HttpUrl(*server_), server_->zmq_endpoint()}) {
    const std::string out = Path("scene-remote.bvh");
    const CommandResult r = Client("convert --server " + url + " --from " + Path("scene40") +
                                   " --size 1920 1080 --refine off --batch 7 --quiet -o " + out);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_TRUE(FileText(out) == local) << url << ": the remote main performer differs from mocapnet convert's";
  }
}

TEST_F(ClientTest, AFrameOfMorePeopleThanTheLimitIsRefusedAsLocalConversionRefusesIt) {
  // The server refuses such a frame (kMaxPeoplePerFrame); the client refuses
  // the file before sending anything, with mocapnet convert's own line.
  fs::create_directories(*dir_ / "crowd17");
  const std::string crowd = test_support::WriteCrowdFile(Path("crowd17"), kMaxPeoplePerFrame + 1, 4);
  const std::string refusal = crowd + " frame 4 has 17 people; at most 16 per frame";
  const std::string out = Path("crowd-remote.bvh");
  const CommandResult local = RunBinary(MOCAPNET_BIN, "convert --from " + crowd + " --size 1920 1080 --models " +
                                                          MOCAPNET_SOURCE_DIR "/models -o " + out);
  EXPECT_EQ(local.exit_code, 1);
  EXPECT_NE(local.output.find(refusal), std::string::npos) << local.output;
  for (const std::string& url : {HttpUrl(*server_), server_->zmq_endpoint()}) {
    const CommandResult r = Client("convert --server " + url + " --from " + crowd + " --size 1920 1080 -o " + out);
    EXPECT_EQ(r.exit_code, 1) << url;
    EXPECT_NE(r.output.find(refusal), std::string::npos) << url << ": " << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_FALSE(fs::exists(out));
  }
  // At the limit every person goes to the server, and remote equals local.
  fs::create_directories(*dir_ / "crowd16");
  test_support::WriteCrowdFile(Path("crowd16"), kMaxPeoplePerFrame, 4);
  EXPECT_EQ(Frames("crowd16").front().size(), 16u);
  const std::string same = LocalBvh("crowd16", "1.0", "30", "offline", "off");
  ASSERT_FALSE(same.empty());
  const CommandResult full = Client("convert --server " + HttpUrl(*server_) + " --from " + Path("crowd16") +
                                    " --size 1920 1080 --refine off --quiet -o " + out);
  ASSERT_EQ(full.exit_code, 0) << full.output;
  EXPECT_TRUE(FileText(out) == same) << "16 people: the remote conversion differs from mocapnet convert's";
  fs::remove(out);
}

TEST_F(ClientTest, ConvertWithRefinementEqualsLocalRefinedConversion) {
  const std::string out = Path("refined-remote.bvh"), local = Path("refined-local.bvh");
  const CommandResult r = Client("convert --server " + HttpUrl(*server_) + " --from " + Path("kp40") +
                                 " --size 1920 1080 --lambda 2.0 --batch 7 --refine on --refine-iterations 3 -o " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const CommandResult l = RunBinary(MOCAPNET_BIN, "convert --quiet --from " + Path("kp40") + " --size 1920 1080 --models " +
                                                      MOCAPNET_SOURCE_DIR "/models --lambda 2.0 --refine on --refine-iterations 3 -o " + local);
  ASSERT_EQ(l.exit_code, 0) << l.output;
  EXPECT_TRUE(FileText(out) == FileText(local)) << "refined over HTTP differs from mocapnet convert --refine on";
  // Given factors and off go through too, each as mocapnet convert with the same.
  for (const std::string proportions : {"off", "thigh=1.1,upper_arm=0.92"}) {
    const CommandResult given = Client("convert --server " + server_->zmq_endpoint() + " --from " + Path("kp40") +
                                       " --size 1920 1080 --lambda 2.0 --batch 7 --refine on --refine-iterations 3 --proportions " +
                                       proportions + " -o " + out);
    ASSERT_EQ(given.exit_code, 0) << given.output;
    const CommandResult same = RunBinary(MOCAPNET_BIN, "convert --quiet --from " + Path("kp40") + " --size 1920 1080 --models " +
                                                           MOCAPNET_SOURCE_DIR "/models --lambda 2.0 --refine on --refine-iterations 3 --proportions " +
                                                           proportions + " -o " + local);
    ASSERT_EQ(same.exit_code, 0) << same.output;
    EXPECT_TRUE(FileText(out) == FileText(local)) << "--proportions " << proportions << " over ZeroMQ differs from mocapnet convert";
  }
  EXPECT_NE(Client("convert --server " + HttpUrl(*server_) + " --from " + Path("kp40") +
                   " --size 1920 1080 --proportions thigh=3 -o " + out).output.find("--proportions: proportions.thigh must be in [0.5, 1.5], got 3"),
            std::string::npos);
  EXPECT_FALSE(FileText(out) == LocalBvh("kp40", "2.0", "30", "offline", "off")) << "the refinement changed nothing";
  EXPECT_NE(Client("convert --server " + HttpUrl(*server_) + " --from " + Path("kp40") +
                   " --size 1920 1080 --refine maybe -o " + out).exit_code, 0);
}

TEST_F(ClientTest, TheLensIsSentSoRemoteAndLocalAgree) {
  const std::string out = Path("remote-75.bvh");
  const CommandResult r = Client("convert --server " + HttpUrl(*server_) + " --from " + Path("kp40") +
                                 " --size 1920 1080 --lambda 2.0 --fov 75 -o " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(FileText(out) == LocalBvh("kp40", "2.0", "30", "offline", "on", "75"));
  EXPECT_FALSE(FileText(out) == LocalBvh("kp40", "2.0")) << "the lens changes the root";
  for (const std::string bad : {"--fov 0", "--focal -2", "--coordinates cm"}) {
    const CommandResult refused = Client("convert --server " + HttpUrl(*server_) + " --from " + Path("kp40") +
                                         " --size 1920 1080 " + bad + " -o " + Path("never.bvh"));
    EXPECT_EQ(refused.exit_code, 1) << bad << ": " << refused.output;
    EXPECT_EQ(std::count(refused.output.begin(), refused.output.end(), '\n'), 1) << refused.output;
    EXPECT_NE(refused.output.find(bad.substr(0, bad.find(' '))), std::string::npos) << refused.output;
  }
}

TEST_F(ClientTest, AStreamAtAHighRateLosesAndReordersNothing) {
  const std::vector<SentFrame> frames = Frames("kp300");
  ASSERT_EQ(frames.size(), 300u);
  const std::string local = LocalBvh("kp300", "1.0", "1000", "causal", "off");
  for (const std::string& url : {HttpUrl(*server_), server_->zmq_endpoint()}) {
    StreamOptions options;
    options.session = {.width = 1920, .height = 1080, .fps = 1000.0, .lambda = 1.0, .filter = "causal"};
    options.depth = 8;
    int progress_calls = 0;
    options.progress = [&](const StreamProgress& p) {
      ++progress_calls;
      EXPECT_LE(p.answered, p.sent);
    };
    Result<StreamOutcome> outcome = StreamRemotely(EndpointOf(url), ClientOptions(), frames, options);
    ASSERT_TRUE(outcome.ok()) << outcome.status().message();
    EXPECT_TRUE(outcome->failure.ok()) << outcome->failure.message();
    EXPECT_EQ(outcome->sent, 300);
    EXPECT_EQ(outcome->answered, 300);
    EXPECT_EQ(outcome->kept, 300);
    EXPECT_EQ(progress_calls, 300);
    EXPECT_EQ(outcome->latencies_ms.size(), 300u);
    EXPECT_FALSE(outcome->assembled_locally);
    EXPECT_TRUE(outcome->bvh == local) << url << ": the streamed BVH differs from mocapnet convert";
  }
}

TEST_F(ClientTest, StreamCommandSavesTheCompleteBvh) {
  const std::string out = Path("streamed.bvh");
  const CommandResult r = Client("stream --server " + server_->zmq_endpoint() + " --from " + Path("kp40") +
                                 " --size 1920 1080 --fps 400 --lambda 2.0 -o " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("40 frames (+ T-pose); 40 sent, 40 answered"), std::string::npos) << r.output;
  EXPECT_TRUE(FileText(out) == LocalBvh("kp40", "2.0", "400", "causal", "off"));
}

// Stops the server once `after` frames were answered; the stream keeps what it has.
void StreamLosingTheServer(const std::string& protocol, const std::vector<SentFrame>& frames, const std::string& local) {
  std::unique_ptr<server::Server> server = StartServer();
  ASSERT_TRUE(server);
  const std::string url = protocol == "http" ? HttpUrl(*server) : server->zmq_endpoint();
  StreamOptions options;
  options.session = {.width = 1920, .height = 1080, .fps = 1000.0, .lambda = 1.0, .filter = "causal"};
  options.depth = 4;
  options.progress = [&](const StreamProgress& p) {
    if (p.answered == 50) server->Stop();
  };
  ClientOptions client;
  client.connect_timeout = std::chrono::milliseconds(200);
  client.timeout = std::chrono::milliseconds(3000);
  client.retries = 1;
  Result<StreamOutcome> outcome = StreamRemotely(EndpointOf(url), client, frames, options);
  ASSERT_TRUE(outcome.ok()) << outcome.status().message();
  EXPECT_TRUE(outcome->assembled_locally) << protocol;
  EXPECT_FALSE(outcome->failure.ok());
  EXPECT_GE(outcome->kept, 50) << protocol;
  EXPECT_LT(outcome->kept, 300) << protocol;
  EXPECT_LE(outcome->kept, outcome->answered);
  // The rows kept are the server's: the local conversion's first frames.
  const std::vector<std::string> kept = MotionLines(outcome->bvh), all = MotionLines(local);
  ASSERT_EQ(kept.size(), static_cast<size_t>(outcome->kept) + 1);
  for (size_t i = 0; i < kept.size(); ++i) ASSERT_EQ(kept[i], all[i]) << protocol << " frame " << i;
}

TEST_F(ClientTest, AStreamThatLosesTheServerKeepsTheFramesAnswered) {
  const std::vector<SentFrame> frames = Frames("kp300");
  const std::string local = LocalBvh("kp300", "1.0", "1000", "causal", "off");
  for (const std::string protocol : {"http", "zmq"}) StreamLosingTheServer(protocol, frames, local);
}

// The count of successful appends over `route` in the server's metrics.
int AppendsAnswered(Connection& connection, const std::string& route) {
  const Exchange e = connection.Call(MakeRequest("metrics"));
  const std::string key = "route=\"" + route + "\",code=\"200\"} ";
  const size_t at = e.reply.text.find(key);
  return at == std::string::npos ? 0 : std::atoi(e.reply.text.c_str() + at + key.size());
}

// Starts `command` (a shell line) as a child process.
pid_t Spawn(const std::string& command) {
  const std::string line = "exec " + command;  // before fork: the child may not allocate until exec
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", line.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

// Waits (bounded) until the server answered `count` appends over `route`.
void AwaitAppends(const server::Server& server, const std::string& route, int count) {
  std::unique_ptr<Connection> metrics = std::move(Connection::Open(EndpointOf(HttpUrl(server)), {})).value();
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (AppendsAnswered(*metrics, route) < count && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

int ExitCode(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST_F(ClientTest, SigtermEndsAStreamWithTheBvhOfTheFramesSent) {
  std::unique_ptr<server::Server> server = StartServer();
  ASSERT_TRUE(server);
  const std::string out = Path("stopped.bvh"), log = Path("stopped.log");
  const pid_t pid = Spawn(std::string(MOCAPNET_CLIENT_BIN) + " stream --server " + HttpUrl(*server) + " --from " +
                          Path("kp300") + " --size 1920 1080 --fps 50 -o " + out + " > " + log + " 2>&1");
  ASSERT_GT(pid, 0);
  AwaitAppends(*server, "/v1/sessions/{id}/frames", 10);
  kill(pid, SIGTERM);
  const int exit_code = ExitCode(pid);
  const std::string output = FileText(log);
  EXPECT_EQ(exit_code, 0) << output;
  const size_t at = output.find("stopped by SIGTERM after ");
  ASSERT_NE(at, std::string::npos) << output;
  const int sent = std::atoi(output.c_str() + at + 25);
  EXPECT_GE(sent, 10);
  EXPECT_LT(sent, 300);
  const std::vector<std::string> kept = MotionLines(FileText(out)), all = MotionLines(LocalBvh("kp300", "1.0", "50", "causal", "off"));
  ASSERT_EQ(kept.size(), static_cast<size_t>(sent) + 1) << output;
  for (size_t i = 0; i < kept.size(); ++i) ASSERT_EQ(kept[i], all[i]) << "frame " << i;
}

TEST_F(ClientTest, StreamCommandThatLosesTheServerWritesWhatItHasAndExits3) {
  std::unique_ptr<server::Server> server = StartServer();
  ASSERT_TRUE(server);
  const std::string out = Path("lost.bvh"), log = Path("lost.log");
  const pid_t pid = Spawn(std::string(MOCAPNET_CLIENT_BIN) + " stream --server " + server->zmq_endpoint() + " --from " +
                          Path("kp300") + " --size 1920 1080 --fps 50 --connect-timeout-ms 300 -o " + out + " > " + log +
                          " 2>&1");
  ASSERT_GT(pid, 0);
  AwaitAppends(*server, "session.append", 10);
  server->Stop();
  const int exit_code = ExitCode(pid);
  const std::string output = FileText(log);
  EXPECT_EQ(exit_code, 3) << output;
  const size_t at = output.find("lost the server: ");
  ASSERT_NE(at, std::string::npos) << output;
  const size_t wrote = output.find("; wrote the ", at);
  ASSERT_NE(wrote, std::string::npos) << output;
  const int kept = std::atoi(output.c_str() + wrote + 12);
  EXPECT_GE(kept, 10) << output;
  const std::vector<std::string> lines = MotionLines(FileText(out)), all = MotionLines(LocalBvh("kp300", "1.0", "50", "causal", "off"));
  ASSERT_EQ(lines.size(), static_cast<size_t>(kept) + 1) << output;
  for (size_t i = 0; i < lines.size(); ++i) ASSERT_EQ(lines[i], all[i]) << "frame " << i;
}

// A loopback port that accepts connections (the kernel's queue) but never answers.
class SilentListener {
 public:
  SilentListener() : fd_(socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    listen(fd_, 16);
    socklen_t len = sizeof a;
    getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }
  ~SilentListener() { close(fd_); }
  int port() const { return port_; }

 private:
  int fd_, port_ = 0;
};

TEST_F(ClientTest, ASilentServerTimesOutWithAClearLine) {
  const SilentListener silent;
  const std::string port = std::to_string(silent.port());
  const std::string quick = " --connect-timeout-ms 300 --timeout-ms 300 --retries 1 --retry-backoff-ms 10 -o " + Path("x.bvh");
  const CommandResult http = Client("convert --server http://127.0.0.1:" + port + " --from " + Path("kp40") +
                                    " --size 1920 1080" + quick);
  EXPECT_EQ(http.exit_code, 1) << http.output;
  // Opening a session is never repeated after a timeout: it may have been applied.
  EXPECT_NE(http.output.find("opening a session: no reply from http://127.0.0.1:" + port +
                             " (session.open) within 300 ms\n"),
            std::string::npos)
      << http.output;
  const CommandResult zmq = Client("convert --server tcp://127.0.0.1:" + port + " --from " + Path("kp40") +
                                   " --size 1920 1080" + quick);
  EXPECT_EQ(zmq.exit_code, 1) << zmq.output;
  EXPECT_NE(zmq.output.find("cannot connect to tcp://127.0.0.1:" + port), std::string::npos) << zmq.output;
  const CommandResult load = Client("loadtest --server http://127.0.0.1:" + port + " --requests 3 --timeout-ms 300");
  EXPECT_EQ(load.exit_code, 1) << load.output;
  EXPECT_NE(load.output.find("warm-up request: no reply from"), std::string::npos) << load.output;
}

TEST_F(ClientTest, LoadTestStopsAtItsRequestCountAndReportsSaneNumbers) {
  for (const std::string& url : {HttpUrl(*server_), server_->zmq_endpoint()}) {
    for (const bool sessions : {false, true}) {
      LoadTestOptions o;
      o.endpoint = EndpointOf(url);
      o.concurrency = 4;
      o.requests = 60;
      o.frames_per_request = 3;
      o.sessions = sessions;
      o.frames = GeneratedWalkFrames(16, 1920, 1080);
      Result<LoadTestReport> r = RunLoadTest(o);
      ASSERT_TRUE(r.ok()) << r.status().message();
      EXPECT_EQ(r->requests, 60) << url;
      EXPECT_EQ(r->succeeded, 60);
      EXPECT_EQ(r->frames, 180);
      EXPECT_TRUE(r->errors.empty()) << FormatReport(o, *r);
      const LatencySummary& l = r->latency;
      EXPECT_GT(l.min, 0);
      EXPECT_LE(l.min, l.p50);
      EXPECT_LE(l.p50, l.p90);
      EXPECT_LE(l.p90, l.p99);
      EXPECT_LE(l.p99, l.max);
      EXPECT_GT(r->seconds * 1e3, l.max);  // the run lasts at least its slowest request
      EXPECT_NEAR(r->frames_per_second(), 3 * r->requests_per_second(), 1e-6);
    }
  }
}

TEST_F(ClientTest, LoadTestCommandStopsAtItsDurationAndPrintsJson) {
  const CommandResult r = Client("loadtest --server 127.0.0.1:" + server_->zmq_endpoint().substr(16) +
                                 " --protocol zmq --concurrency 2 --duration 0.5 --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json report = json::parse(r.output);
  EXPECT_EQ(report["protocol"], "zmq");
  EXPECT_GT(report["requests"].get<int>(), 0);
  EXPECT_EQ(report["succeeded"], report["requests"]);
  EXPECT_GE(report["seconds"].get<double>(), 0.5);
  EXPECT_TRUE(report["errors"].empty());
  const CommandResult text = Client("loadtest --server " + HttpUrl(*server_) + " --requests 20 --concurrency 3");
  ASSERT_EQ(text.exit_code, 0) << text.output;
  EXPECT_NE(text.output.find("20 sent, 20 ok, 0 failed"), std::string::npos) << text.output;
  EXPECT_NE(text.output.find("errors:     none"), std::string::npos) << text.output;
}

TEST_F(ClientTest, TheLoadTestSendsTheLensItIsGiven) {
  const CommandResult body = Client("loadtest --print-body --size 1920 1080 --fov 80");
  ASSERT_EQ(body.exit_code, 0) << body.output;
  const json sent = json::parse(body.output);
  ASSERT_TRUE(sent.contains("camera")) << body.output;
  EXPECT_NEAR(sent["camera"]["fx"].get<double>(), Camera::ForFrame(1920, 1080, 80).fx, 1e-6);
  EXPECT_FALSE(json::parse(Client("loadtest --print-body --size 1920 1080").output).contains("camera"))
      << "without --fov the server's default lens is used";
  for (const std::string sessions : {"", " --sessions"}) {
    const CommandResult load = Client("loadtest --server " + HttpUrl(*server_) + " --requests 4 --fov 80" + sessions);
    EXPECT_EQ(load.exit_code, 0) << sessions << ": " << load.output;
  }
}

TEST_F(ClientTest, ADeadServerIsReportedInOneLine) {
  const std::string port = std::to_string(mocapnet::test_support::UnusedLoopbackPort());
  const std::string quick = " --connect-timeout-ms 200 --retries 1 --retry-backoff-ms 10";
  for (const std::string& url : {"http://127.0.0.1:" + port, "tcp://127.0.0.1:" + port}) {
    const std::string out = Path("never.bvh");
    const CommandResult convert =
        Client("convert --server " + url + " --from " + Path("kp40") + " --size 1920 1080 -o " + out + quick);
    EXPECT_EQ(convert.exit_code, 1) << convert.output;
    EXPECT_NE(convert.output.find("cannot connect to " + url), std::string::npos) << convert.output;
    // HTTP retries a refused connection; ZeroMQ reconnected all along and does not.
    const bool http = url.starts_with("http");
    EXPECT_EQ(convert.output.find("(2 attempts)") != std::string::npos, http) << convert.output;
    EXPECT_EQ(std::count(convert.output.begin(), convert.output.end(), '\n'), 1) << convert.output;
    EXPECT_FALSE(fs::exists(out));
    const CommandResult load = Client("loadtest --server " + url + " --requests 5" + quick);
    EXPECT_EQ(load.exit_code, 1) << load.output;
    EXPECT_NE(load.output.find("cannot connect to " + url), std::string::npos) << load.output;
    const CommandResult stream =
        Client("stream --server " + url + " --from " + Path("kp40") + " --size 1920 1080 --fps 30 -o " + out + quick);
    EXPECT_EQ(stream.exit_code, 1) << stream.output;
    EXPECT_NE(stream.output.find("opening a session: cannot connect"), std::string::npos) << stream.output;
  }
}

TEST_F(ClientTest, ServerRefusalsAndBadInputFailWithOneClearLine) {
  const std::string out = Path("never.bvh");
  const CommandResult lambda = Client("convert --server " + HttpUrl(*server_) + " --from " + Path("kp40") +
                                      " --size 1920 1080 --lambda 3 -o " + out);
  EXPECT_EQ(lambda.exit_code, 1);
  EXPECT_NE(lambda.output.find("answered 400 unknown_lambda: no model for lambda 3.0"), std::string::npos)
      << lambda.output;
  EXPECT_EQ(std::count(lambda.output.begin(), lambda.output.end(), '\n'), 1) << lambda.output;

  fs::create_directories(*dir_ / "bad");
  std::ofstream(*dir_ / "bad" / "clip_000000000000_keypoints.json") << "{\"people\": [{\"pose_keypoints_2d\": [1, 2]}]}";
  const CommandResult bad = Client("convert --from " + Path("bad") + " --size 1920 1080 -o " + out);
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.output.find("clip_000000000000_keypoints.json"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(out));

  for (const std::string args : {"convert --server ftp://x:1 --from a --size 1 1 -o b", "loadtest --concurrency 2",
                                 "loadtest --server http://127.0.0.1:1 --protocol zmq --requests 1",
                                 "stream --from a --size 640 480 -o b"}) {
    const CommandResult r = Client(args);
    EXPECT_EQ(r.exit_code, 1) << args << ": " << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  }
  EXPECT_EQ(Client("convert --srv x").exit_code, 2);
  const CommandResult help = Client("loadtest --help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* option : {"--server", "--protocol", "--concurrency", "--requests", "--duration",
                             "--frames-per-request", "--lambda", "--sessions", "--json", "--timeout-ms", "--retries"}) {
    EXPECT_NE(help.output.find(option), std::string::npos) << option;
  }
}

// A connection whose first attempt is applied by the server but whose reply
// is lost (it reports a timeout), as when a network drops a reply.
class LostFirstReply : public Connection {
 public:
  LostFirstReply(const Endpoint& e, ClientOptions o) : Connection(e, o), real_(std::move(Connection::Open(e, Once(o))).value()) {}

 protected:
  Exchange Attempt(const Request& request) override {
    Exchange e = real_->Call(request);
    if (attempts_++ == 0) return Exchange{TransportError::kTimedOut, "reply lost", {}, "", 0, false};
    return e;
  }

 private:
  static ClientOptions Once(ClientOptions o) {
    o.retries = 0;
    return o;
  }
  std::unique_ptr<Connection> real_;
  int attempts_ = 0;
};

TEST_F(ClientTest, RetriesRepeatOnlyWhatIsHarmlessAndNumberedAppendsApplyOnce) {
  const Endpoint endpoint = EndpointOf(HttpUrl(*server_));
  ClientOptions o;
  o.retry_backoff = std::chrono::milliseconds(1);
  const std::vector<SentFrame> frames = Frames("kp40");
  Result<std::unique_ptr<Connection>> plain = Connection::Open(endpoint, o);
  ASSERT_TRUE(plain.ok());
  Result<std::string> session = OpenSession(**plain, {.width = 1920, .height = 1080, .fps = 30.0});
  ASSERT_TRUE(session.ok()) << session.status().message();

  LostFirstReply numbered(endpoint, o);
  const Exchange applied_once = numbered.Call(AppendRequest(*session, 0, std::span(frames).first(2)));
  EXPECT_EQ(applied_once.attempts, 2);
  EXPECT_TRUE(applied_once.retried_duplicate) << applied_once.reply.body.dump();

  LostFirstReply unnumbered(endpoint, o);
  const Exchange once = unnumbered.Call(MakeRequest("session.append", {{"frames", FramesJson(std::span(frames).first(1))}},
                                                    *session));
  EXPECT_EQ(once.attempts, 1);
  EXPECT_EQ(once.error, TransportError::kTimedOut);

  LostFirstReply open(endpoint, o);
  EXPECT_EQ(open.Call(OpenSessionRequest({.width = 640, .height = 480, .fps = 30.0})).attempts, 1);

  LostFirstReply estimate(endpoint, o);
  const Exchange estimated = estimate.Call(EstimateRequest(1920, 1080, std::nullopt, std::span(frames).first(1)));
  EXPECT_EQ(estimated.attempts, 2);
  EXPECT_EQ(estimated.reply.status, 200);

  // Frames 0, 1 (appended once) and 2: the session holds exactly three.
  Result<std::string> bvh = FetchSessionBvh(**plain, *session);
  ASSERT_TRUE(bvh.ok()) << bvh.status().message();
  EXPECT_EQ(MotionLines(*bvh).size(), 4u);
  EXPECT_TRUE(CloseSession(**plain, *session).ok());
}

TEST_F(ClientTest, EveryOperationTheClientNamesReachesItsRouteOverHttp) {
  std::unique_ptr<Connection> http = std::move(Connection::Open(EndpointOf(HttpUrl(*server_)), {})).value();
  for (const proto::Operation& op : proto::kOperations) {
    if (!op.zmq) continue;  // a client names operations by their ZeroMQ op
    const Exchange e = http->Call(MakeRequest(op.name, nlohmann::json::object(), op.needs_session ? "0" : ""));
    ASSERT_TRUE(e.delivered()) << op.name << ": " << e.error_text;
    EXPECT_EQ(e.reply.error_message().find("unknown operation"), std::string::npos) << op.name;
    EXPECT_EQ(e.reply.error_message().find("no route"), std::string::npos) << op.name << ": " << e.reply.error_message();
  }
  // The one-shot conversion over HTTP: the BVH itself.
  const std::vector<SentFrame> frames = Frames("kp40");
  Request convert = EstimateRequest(1920, 1080, std::nullopt, frames);
  convert.op = "convert";
  const Exchange converted = http->Call(convert);
  ASSERT_TRUE(converted.delivered()) << converted.error_text;
  EXPECT_EQ(converted.reply.status, 200) << converted.reply.error_message();
  EXPECT_TRUE(converted.reply.text.starts_with("HIERARCHY")) << converted.reply.text.substr(0, 100);
}

TEST(Endpoint, UrlsNameTheProtocolHostAndPort) {
  Result<Endpoint> http = ParseEndpoint("http://127.0.0.1:8080/");
  ASSERT_TRUE(http.ok());
  EXPECT_EQ(http->protocol, Protocol::kHttp);
  EXPECT_EQ(http->host, "127.0.0.1");
  EXPECT_EQ(http->port, 8080);
  Result<Endpoint> zmq = ParseEndpoint("tcp://localhost:5555");
  ASSERT_TRUE(zmq.ok());
  EXPECT_EQ(zmq->protocol, Protocol::kZmq);
  EXPECT_EQ(zmq->port, 5555);
  for (const char* bad : {"127.0.0.1:8080", "http://127.0.0.1", "http://:80", "tcp://h:0", "tcp://h:99999", "udp://h:1"}) {
    EXPECT_FALSE(ParseEndpoint(bad).ok()) << bad;
  }
}

TEST(Latency, PercentilesAreNearestRank) {
  std::vector<double> ms;
  for (int i = 100; i >= 1; --i) ms.push_back(i);
  const LatencySummary l = Summarize(ms);
  EXPECT_EQ(l.min, 1);
  EXPECT_EQ(l.p50, 50);
  EXPECT_EQ(l.p90, 90);
  EXPECT_EQ(l.p99, 99);
  EXPECT_EQ(l.max, 100);
  std::vector<double> one = {7};
  EXPECT_EQ(Summarize(one).p99, 7);
}

}  // namespace
}  // namespace mocapnet::client
