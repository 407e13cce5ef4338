// What an adversarial or careless client does (issue 25), against a real
// Server on loopback: raw sockets that write exactly the bytes an attacker
// would, every read and wait bounded. Memory bounds are read from /proc with
// margins far from both the fixed and the unfixed behaviour.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <future>
#include <thread>

#include "raw_client.h"
#include "sessions.h"
#include "test_clients.h"

namespace mocapnet::server {
namespace {

using nlohmann::json;
using testing::Chunked;
using testing::Dealer;
using testing::ErrorCode;
using testing::Http;
using testing::Post;
using testing::ProcStatusMb;
using testing::Raw;
using testing::RawReply;
using testing::ResetPeakRss;
using testing::StartServer;
using testing::TestOptions;
using Clock = std::chrono::steady_clock;

std::string EmptyFrames(size_t bytes) {
  std::string body = "{\"frames\":[{}";
  while (body.size() + 5 < bytes) body += ",{}";
  return body + "]}";
}

class Hardening : public ::testing::Test {
 protected:
  void Start(ServerOptions options) {
    server_ = StartServer(options);
    ASSERT_TRUE(server_);
    port_ = server_->http_port();
  }
  // A normal client's health check, answered (within the client's timeouts).
  void ExpectHealthy() {
    Http http(port_);
    EXPECT_EQ(http.Get("/healthz").status, 200);
  }
  std::unique_ptr<Server> server_;
  int port_ = 0;
};

TEST_F(Hardening, ChunkedBodiesHaveTheSizeLimitOfSizedOnes) {
  ServerOptions options = TestOptions();
  options.max_body_bytes = 64 << 10;
  Start(options);
  const testing::WalkFrames walk = testing::MakeWalkFrames(2);
  const std::string good = json{{"width", 1920}, {"height", 1080}, {"frames", testing::FramesJson(walk, 0, 2)}}.dump();
  Raw ok(port_);
  ok.Send("POST /v1/estimate HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n" +
          Chunked(good, 1000));
  const RawReply estimated = ok.Read();
  EXPECT_EQ(estimated.status, 200) << estimated.body;
  EXPECT_EQ(estimated.Json()["frames"].size(), 2u);

  Raw big(port_);
  big.Send("POST /v1/estimate HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n");
  std::string sent;
  const std::string chunk = Chunked(std::string(16 << 10, ' '), 16 << 10);
  for (int i = 0; i < 8 && big.Send(chunk.substr(0, chunk.size() - 5)); ++i) {}
  const RawReply refused = big.Read();
  EXPECT_EQ(refused.status, 413);
  EXPECT_EQ(refused.code(), "body_too_large");
  EXPECT_TRUE(big.ClosedWithin(std::chrono::seconds(5)));
  ExpectHealthy();
}

TEST_F(Hardening, APostWithoutALengthIsRefusedNotReadWhole) {
  Start(TestOptions());
  Raw client(port_);
  client.Send("POST /v1/estimate HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\r\n{\"frames\": [");
  const std::string filler(64 << 10, ' ');
  auto streaming = std::async(std::launch::async, [&] {
    for (int i = 0; i < 1600 && client.Send(filler); ++i) {}  // up to 100 MB, until the server closes
  });
  const RawReply r = client.Read();
  EXPECT_EQ(r.status, 411);
  EXPECT_EQ(r.code(), "length_required");
  EXPECT_NE(r.body.find("Content-Length"), std::string::npos);
  streaming.wait();
  ExpectHealthy();
}

TEST_F(Hardening, AHeaderFloodIsRefused) {
  Start(TestOptions());
  Raw client(port_);
  client.Send("GET /healthz HTTP/1.1\r\nHost: x\r\n");
  const std::string header = "X-Flood: " + std::string(90, 'a') + "\r\n";
  std::string many;
  for (int i = 0; i < 1000; ++i) many += header;
  for (int i = 0; i < 1000 && client.Send(many); ++i) {}  // up to 1,000,000 headers
  const RawReply r = client.Read();
  EXPECT_EQ(r.status, 431);
  EXPECT_EQ(r.code(), "headers_too_large");
  Raw counted(port_);
  std::string few = "GET /healthz HTTP/1.1\r\n";
  for (int i = 0; i < 150; ++i) few += "X-" + std::to_string(i) + ": 1\r\n";
  counted.Send(few + "\r\n");
  EXPECT_EQ(counted.Read().status, 431);
  ExpectHealthy();
}

TEST_F(Hardening, ManySmallValuesAreRefusedWhileParsingAtABoundedMultipleOfTheirSize) {
  Start(TestOptions());
  const std::string empty_frames = EmptyFrames(8 << 20);
  const std::string junk = "{\"frames\": [], \"junk\": [" + EmptyFrames(8 << 20).substr(11);
  // Before: +270-320 MB per request, 8 at once 2.9 GB.
  ResetPeakRss("self");
  const double before = ProcStatusMb("self", "VmRSS:");
  std::vector<std::future<RawReply>> replies;
  for (int i = 0; i < 4; ++i) {
    replies.push_back(std::async(std::launch::async, [&, i] {
      Raw client(port_);
      client.Send(Post("/v1/estimate", i % 2 ? junk : empty_frames));
      return client.Read(std::chrono::seconds(60));
    }));
  }
  for (int i = 0; i < 4; ++i) {
    const RawReply r = replies[i].get();
    EXPECT_EQ(r.status, 413) << r.body;
    EXPECT_EQ(r.code(), i % 2 ? "body_too_large" : "too_many_frames") << r.body;
  }
  const double growth = ProcStatusMb("self", "VmHWM:") - before;
  std::printf("peak growth for 4 requests of 8 MiB of empty objects: %.0f MB\n", growth);
  // 4 bodies (and the test's own 3 copies of each) with their parse bounded: about 250 MB; unbounded over 1 GB.
  EXPECT_LT(growth, 600);
}

TEST_F(Hardening, SlowClientsCannotHoldEveryThreadAndMustSendARequestInTime) {
  ServerOptions options = TestOptions();
  options.http_threads = 8;
  options.max_connections_per_client = 4;
  options.http_read_timeout_s = 2;
  Start(options);
  // Slowloris from another address: a byte every 200 ms on 12 connections.
  std::vector<std::thread> slow;
  std::atomic<int> timed_out{0}, refused{0};
  for (int i = 0; i < 12; ++i) {
    slow.emplace_back([&] {
      Raw attacker(port_, "127.0.0.2");
      const std::string head = "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: " + std::string(100, 'a');
      for (size_t at = 0; at < head.size(); ++at) {
        const RawReply r = attacker.Read(std::chrono::milliseconds(200));
        if (r.code() == "request_timeout") ++timed_out;
        if (r.code() == "too_many_connections") ++refused;
        if (r.status != 0 || !attacker.Send(head.substr(at, 1))) break;
      }
    });
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  for (int i = 0; i < 3; ++i) ExpectHealthy();  // the other threads still serve
  for (std::thread& t : slow) t.join();
  EXPECT_EQ(timed_out, 4);  // whole-request deadline, though bytes kept coming
  EXPECT_EQ(refused, 8);    // beyond 4 connections per address
}

TEST_F(Hardening, StopEndsPromptlyWhileClientsTrickleBytes) {
  ServerOptions options = TestOptions();
  options.http_read_timeout_s = 60;
  Start(options);
  std::atomic<bool> done{false};
  std::vector<std::thread> slow;
  for (int i = 0; i < 6; ++i) {
    slow.emplace_back([&, i] {
      Raw attacker(port_, i % 2 ? "127.0.0.3" : "127.0.0.4");
      for (int at = 0; !done && attacker.Send(at == 0 ? "GET /healthz HTTP/1.1\r\n" : "X"); ++at) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    });
  }
  Raw idle(port_);  // a kept-alive connection between requests
  idle.Send("GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_EQ(idle.Read().status, 200);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto start = Clock::now();
  server_->Stop();
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  done = true;
  for (std::thread& t : slow) t.join();
  // Mid-request connections get the stop grace (2 s); before: until the clients stopped.
  EXPECT_LT(seconds, 5) << "Stop() took " << seconds << " s";
}

TEST_F(Hardening, PipelinedRequestsAreAllAnsweredInOrder) {
  Start(TestOptions());
  Raw client(port_);
  std::string six;
  for (int i = 0; i < 6; ++i) six += "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n";
  client.Send(six);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(client.Read().status, 200) << "reply " << i;
  std::string pairs;
  for (int i = 0; i < 200; ++i) {
    pairs += Post("/v1/sessions", R"({"width": 640, "height": 480, "lambda": 7})") + "GET /v1/models HTTP/1.1\r\nHost: x\r\n\r\n";
  }
  auto writing = std::async(std::launch::async, [&] { client.Send(pairs); });
  for (int i = 0; i < 200; ++i) {
    const RawReply post = client.Read(), get = client.Read();
    ASSERT_EQ(post.code(), "unknown_lambda") << "pair " << i;
    ASSERT_EQ(get.status, 200) << "pair " << i;
  }
  writing.wait();
}

TEST_F(Hardening, MalformedFramingGetsAClearStatus) {
  Start(TestOptions());
  struct Case {
    std::string request;
    int status;
    const char* code;
  };
  const Case cases[] = {
      {"POST /v1/estimate HTTP/1.1\r\nContent-Length: -1\r\n\r\n", 400, "invalid_request"},
      {"POST /v1/estimate HTTP/1.1\r\nContent-Length: 1\r\nContent-Length: 2\r\n\r\nab", 400, "invalid_request"},
      {"POST /v1/estimate HTTP/1.1\r\nContent-Length: 3\r\nTransfer-Encoding: chunked\r\n\r\n", 400, "invalid_request"},
      {"BREW /healthz HTTP/1.1\r\n\r\n", 501, "not_implemented"},
      {"GET /healthz HTTP/2.0\r\n\r\n", 505, "http_version_not_supported"},
      {"GET /" + std::string(9000, 'a') + " HTTP/1.1\r\n\r\n", 414, "uri_too_long"},
      {"GET /healthz HTTP/1.1\r\nno colon here\r\n\r\n", 400, "invalid_request"},
  };
  for (const Case& c : cases) {
    Raw client(port_);
    client.Send(c.request);
    const RawReply r = client.Read();
    EXPECT_EQ(r.status, c.status) << c.request.substr(0, 60);
    EXPECT_EQ(r.code(), c.code) << c.request.substr(0, 60);
  }
  // Told 413 before it sends 50 MB, not "100 Continue".
  Raw expecting(port_);
  expecting.Send("POST /v1/estimate HTTP/1.1\r\nContent-Length: 50000000\r\nExpect: 100-continue\r\n\r\n");
  EXPECT_EQ(expecting.Read().status, 413);
  Raw small(port_);
  small.Send("POST /v1/estimate HTTP/1.1\r\nContent-Length: 2\r\nExpect: 100-continue\r\n\r\n");
  EXPECT_EQ(small.Read().status, 100);
  small.Send("{}");
  EXPECT_EQ(small.Read().code(), "invalid_request");
}

TEST_F(Hardening, AClientThatHalfClosesAfterItsRequestIsAnswered) {
  Start(TestOptions());
  for (const char* version : {"HTTP/1.0", "HTTP/1.1"}) {
    Raw client(port_);
    client.Send(std::string("GET /healthz ") + version + "\r\nHost: x\r\n\r\n");
    client.HalfClose();
    const RawReply r = client.Read();
    EXPECT_EQ(r.status, 200) << version;
    EXPECT_NE(r.body.find("alive"), std::string::npos) << version;
  }
}

TEST_F(Hardening, ZeroMqQueuedRequestsAreBoundedInBytes) {
  ServerOptions options = TestOptions();
  options.zmq_threads = 1;
  options.max_body_bytes = 1 << 20;
  options.max_request_bytes = 1 << 20;  // one message at a time
  Start(options);
  Dealer dealer(server_->zmq_endpoint());
  const testing::WalkFrames walk = testing::MakeWalkFrames(64);
  json estimate = {{"op", "estimate"}, {"width", 1920}, {"height", 1080}, {"frames", testing::FramesJson(walk, 0, 64)}};
  estimate["pad"] = std::string((1 << 20) - estimate.dump().size() - 64, 'x');
  const std::string message = estimate.dump();
  for (int i = 0; i < 30; ++i) dealer.SendParts({message});
  int busy = 0;
  for (int i = 0; i < 30; ++i) busy += ErrorCode(dealer.Receive()) == "server_busy";
  EXPECT_GT(busy, 0);  // at most 1 MiB queued; before: all 30 MiB
  EXPECT_EQ(dealer.Call({{"op", "health"}})["status"], 200);
}

TEST_F(Hardening, AZeroMqPeerThatDoesNotReadLosesItsRepliesNotTheServersMemory) {
  Start(TestOptions());
  const testing::WalkFrames walk = testing::MakeWalkFrames(8);
  Dealer setup(server_->zmq_endpoint());
  const std::string id = setup.Call({{"op", "session.open"}, {"width", 1920}, {"height", 1080}})["session"];
  for (int first = 0; first < 1024; first += 256) {
    ASSERT_EQ(setup.Call({{"op", "session.append"}, {"session", id}, {"frames", testing::FramesJson(walk, 0, 256)}})["status"],
              200);
  }
  // ~1.2 MB per BVH reply; 200 unread would be 240 MB.
  testing::DeafDealer deaf(server_->zmq_endpoint());
  const std::string request = json{{"op", "session.bvh"}, {"session", id}}.dump();
  for (int i = 0; i < 200; ++i) deaf.Send(request);
  Http http(port_);
  const std::string dropped =
      "mocapnet_request_errors_total{protocol=\"zmq\",route=\"unread\",error=\"reply_backlog\"}";
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  while (http.Get("/metrics").text.find(dropped) == std::string::npos && Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_NE(http.Get("/metrics").text.find(dropped), std::string::npos);
  Dealer other(server_->zmq_endpoint());
  EXPECT_EQ(other.Call({{"op", "health"}})["status"], 200);
}

TEST_F(Hardening, StopAnswersQueuedZeroMqRequestsShuttingDown) {
  ServerOptions options = TestOptions();
  options.zmq_threads = 1;
  Start(options);
  const testing::WalkFrames walk = testing::MakeWalkFrames(4);
  Dealer dealer(server_->zmq_endpoint());
  const std::string request =
      json{{"op", "estimate"}, {"width", 1920}, {"height", 1080}, {"frames", testing::FramesJson(walk, 0, 4)}}.dump();
  constexpr int kRequests = 1000;
  for (int i = 0; i < kRequests; ++i) dealer.SendParts({request});
  EXPECT_EQ(dealer.Receive()["status"], 200);  // being served
  const auto start = Clock::now();
  std::thread stopping([&] { server_->Stop(); });
  int answered = 1, shutting_down = 0;
  for (; answered < kRequests; ++answered) {
    const json reply = dealer.Receive();
    if (reply.is_null()) break;
    shutting_down += ErrorCode(reply) == "shutting_down";
  }
  stopping.join();
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  EXPECT_EQ(answered, kRequests);  // every request answered
  EXPECT_GT(shutting_down, kRequests / 2);
  EXPECT_LT(seconds, 10) << "Stop() took " << seconds << " s";
}

TEST(HardeningAccess, ASessionBelongsToTheKeyThatOpenedIt) {
  ServerOptions options = TestOptions();
  const std::string a = "first-key-0123456789", b = "other-key-0123456789";
  options.access.keys = a + "," + b;
  char* log_text = nullptr;
  size_t log_size = 0;
  std::FILE* log_file = open_memstream(&log_text, &log_size);
  options.log = {"info", true, log_file};
  Result<std::unique_ptr<Server>> server = Server::Start(options);
  ASSERT_TRUE(server.ok());
  httplib::Client http("127.0.0.1", (*server)->http_port());
  // The scheme is case-insensitive.
  const httplib::Headers mine = {{"Authorization", "bearer " + a}}, theirs = {{"Authorization", "Bearer " + b}};
  const auto opened = http.Post("/v1/sessions", mine, R"({"width": 640, "height": 480})", "application/json");
  ASSERT_EQ(opened->status, 201);
  const std::string id = json::parse(opened->body)["session"];
  const std::string frames = json{{"frames", json::array()}}.dump();
  const auto unknown = http.Get("/v1/sessions/0123456789abcdef0123456789abcdef/bvh", theirs);
  for (const auto& r : {http.Post("/v1/sessions/" + id + "/frames", theirs, frames, "application/json"),
                        http.Get("/v1/sessions/" + id + "/bvh", theirs), http.Delete("/v1/sessions/" + id, theirs)}) {
    EXPECT_EQ(r->status, 404);
    EXPECT_EQ(json::parse(r->body)["error"]["code"], "unknown_session");
  }
  EXPECT_EQ(unknown->status, 404);
  Dealer dealer((*server)->zmq_endpoint());
  EXPECT_EQ(dealer.Call({{"op", "session.bvh"}, {"session", id}, {"key", b}})["status"], 404);
  EXPECT_EQ(dealer.Call({{"op", "session.bvh"}, {"session", id}, {"key", a}})["status"], 200);
  EXPECT_EQ(http.Get("/v1/sessions/" + id + "/bvh", mine)->status, 200);
  EXPECT_EQ(http.Delete("/v1/sessions/" + id, mine)->status, 200);
  (*server)->Stop();
  std::fclose(log_file);
  const std::string logged(log_text, log_size);
  std::free(log_text);
  EXPECT_NE(logged.find("session_opened"), std::string::npos);
  EXPECT_NE(logged.find(SessionLogName(id)), std::string::npos);
  EXPECT_EQ(logged.find(id), std::string::npos);  // the id itself is a secret
}

}  // namespace
}  // namespace mocapnet::server
