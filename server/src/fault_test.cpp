// Faults from outside, against a real server on loopback: clients that hang
// up mid-request or mid-session, a slowloris body, a ZeroMQ peer that leaves
// before its reply, a restart with sessions open. The server must keep
// serving everyone else and never apply half a request. Every wait bounded.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>

#include "test_clients.h"

namespace mocapnet::server {
namespace {

using nlohmann::json;
using testing::Dealer;
using testing::Http;

// A raw TCP connection, for requests no well-behaved client would send.
class RawSocket {
 public:
  explicit RawSocket(int port) : fd_(socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  }
  ~RawSocket() { Close(); }
  void Send(const std::string& bytes) { EXPECT_EQ(send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL), ssize_t(bytes.size())); }
  void Close() {
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
  }
  // Whether the server closed the connection within `seconds` (reading and
  // discarding whatever it sent first).
  bool ClosedByServerWithin(int seconds) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 100) > 0) {
        char buffer[4096];
        if (recv(fd_, buffer, sizeof buffer, 0) <= 0) return true;
      }
    }
    return false;
  }

 private:
  int fd_;
};

std::string PostHead(const std::string& path, size_t content_length) {
  return "POST " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: " +
         std::to_string(content_length) + "\r\n\r\n";
}

class FaultTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ServerOptions options = testing::TestOptions();
    options.http_read_timeout_s = 1;
    server_ = testing::StartServer(options);
    ASSERT_TRUE(server_);
  }
  std::unique_ptr<Server> server_;
  testing::WalkFrames walk_ = testing::MakeWalkFrames(8);
};

TEST_F(FaultTest, ClientsHangingUpMidRequestDoNotDisturbOthers) {
  const std::string body = json({{"width", 1920}, {"height", 1080}, {"frames", testing::FramesJson(walk_, 0, 2)}}).dump();
  Http http(server_->http_port());
  for (int i = 0; i < 20; ++i) {
    RawSocket gone(server_->http_port());
    gone.Send(PostHead("/v1/estimate", body.size()) + body.substr(0, body.size() / 2));
    gone.Close();
    EXPECT_EQ(http.PostText("/v1/estimate", body).status, 200) << "after hang-up " << i;
  }
}

TEST_F(FaultTest, ASlowlorisBodyIsCutOffWhileOthersAreServed) {
  RawSocket slow(server_->http_port());
  slow.Send(PostHead("/v1/estimate", 1000) + "{");  // then nothing: 999 bytes never come
  Http http(server_->http_port());
  EXPECT_EQ(http.Get("/v1/models").status, 200);  // served meanwhile
  EXPECT_TRUE(slow.ClosedByServerWithin(10));    // cut off by --read-timeout (1 s here)
}

TEST_F(FaultTest, AnAppendCutOffMidBodyIsNotAppliedAtAll) {
  Http http(server_->http_port());
  const std::string id = http.Post("/v1/sessions", {{"width", 1920}, {"height", 1080}}).body["session"];
  const std::string append = json({{"first_frame", 0}, {"frames", testing::FramesJson(walk_, 0, 3)}}).dump();
  {
    RawSocket gone(server_->http_port());
    gone.Send(PostHead("/v1/sessions/" + id + "/frames", append.size()) + append.substr(0, append.size() - 10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const testing::HttpReply ok = http.PostText("/v1/sessions/" + id + "/frames", append);
  EXPECT_EQ(ok.status, 200) << ok.text.substr(0, 200);  // frame 0 is still the next one
  Result<Motion> bvh = ParseBvh(http.Get("/v1/sessions/" + id + "/bvh").text, "bvh");
  ASSERT_TRUE(bvh.ok());
  EXPECT_EQ(bvh->frame_count(), 4);  // T-pose + the 3 frames, once
}

TEST_F(FaultTest, AZeroMqPeerThatLeavesBeforeItsReplyIsForgotten) {
  for (int i = 0; i < 10; ++i) {
    Dealer gone(server_->zmq_endpoint());
    gone.Send({{"op", "estimate"}, {"width", 1920}, {"height", 1080}, {"frames", testing::FramesJson(walk_, 0, 4)}});
  }  // each closes at once (linger 0)
  Dealer dealer(server_->zmq_endpoint());
  const json reply = dealer.Call({{"op", "models"}, {"id", "after"}});
  EXPECT_EQ(reply["status"], 200);
}

TEST(ServerRestart, SessionsDoNotSurviveAndClientsAreToldSo) {
  std::string id;
  {
    std::unique_ptr<Server> first = testing::StartServer(testing::TestOptions());
    ASSERT_TRUE(first);
    Http http(first->http_port());
    id = http.Post("/v1/sessions", {{"width", 640}, {"height", 480}}).body["session"];
    first->Stop();
  }
  std::unique_ptr<Server> second = testing::StartServer(testing::TestOptions());
  ASSERT_TRUE(second);
  Http http(second->http_port());
  const testing::HttpReply r = http.Get("/v1/sessions/" + id + "/bvh");
  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(r.body["error"]["code"], "unknown_session");
  EXPECT_NE(r.body["error"]["message"].get<std::string>().find("no session " + id), std::string::npos);
}

}  // namespace
}  // namespace mocapnet::server
