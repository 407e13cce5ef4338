// The estimate route the front answers itself (DirectRequest) against the
// same route answered by cpp-httplib: a target with a query string is not
// direct, and the library routes it to the same operation.
#include "http_front.h"

#include <gtest/gtest.h>

#include <regex>
#include <tuple>

#include "raw_client.h"
#include "test_clients.h"
#include "testing.h"

namespace mocapnet::server {
namespace {

using nlohmann::json;
using testing::Raw;
using testing::RawReply;

std::string Head(const std::string& request_line, const std::string& headers) {
  return request_line + "\r\n" + headers + "Content-Length: 2\r\n\r\n";
}

TEST(DirectRequestTest, OnlyAPostOfTheExactPathIsDirect) {
  EXPECT_TRUE(DirectRequest::Of(Head("POST /v1/estimate HTTP/1.1", ""), "/v1/estimate"));
  EXPECT_FALSE(DirectRequest::Of(Head("POST /v1/estimate?x=1 HTTP/1.1", ""), "/v1/estimate"));
  EXPECT_FALSE(DirectRequest::Of(Head("POST /v1/estimates HTTP/1.1", ""), "/v1/estimate"));
  EXPECT_FALSE(DirectRequest::Of(Head("POST /v1/estimate/ HTTP/1.1", ""), "/v1/estimate"));
  EXPECT_FALSE(DirectRequest::Of(Head("GET /v1/estimate HTTP/1.1", ""), "/v1/estimate"));
  EXPECT_FALSE(DirectRequest::Of(Head("POST /v1/bvh HTTP/1.1", ""), "/v1/estimate"));
  EXPECT_FALSE(DirectRequest::Of(Head("POST /v1/estimate HTTP/1.1", ""), "/v1/bvh"));
  EXPECT_FALSE(DirectRequest::Of(Head("POST /v1/estimate HTTP/1.1", ""), "/v1/estimate")->http10);
  EXPECT_TRUE(DirectRequest::Of(Head("POST /v1/estimate HTTP/1.0", ""), "/v1/estimate")->http10);
}

TEST(DirectRequestTest, RequestsWithHeadersTheLibraryActsOnGoThroughIt) {
  for (const char* header : {"Accept-Encoding: gzip\r\n", "accept-encoding: br\r\n", "Content-Encoding: gzip\r\n",
                             "Range: bytes=0-10\r\n", "Content-Type: multipart/form-data; boundary=x\r\n",
                             "Content-Type: application/x-www-form-urlencoded\r\n"}) {
    EXPECT_FALSE(DirectRequest::Of(Head("POST /v1/estimate HTTP/1.1", header), "/v1/estimate")) << header;
  }
  EXPECT_TRUE(DirectRequest::Of(Head("POST /v1/estimate HTTP/1.1", "Content-Type: application/json\r\n"), "/v1/estimate"));
}

TEST(DirectRequestTest, HeadersAreReadWithoutCaseTrimmedAndTheFirstOfRepeatedOnes) {
  const std::optional<DirectRequest> r = DirectRequest::Of(
      Head("POST /v1/estimate HTTP/1.1", "authorization:   Bearer k1  \r\nAuthorization: Bearer k2\r\n"
                                         "CONNECTION: close\r\nx-forwarded-for: 10.0.0.1, 10.0.0.2\r\nHost: x\r\n"),
      "/v1/estimate");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->authorization, "Bearer k1");
  EXPECT_EQ(r->connection, "close");
  EXPECT_EQ(r->forwarded_for, "10.0.0.1, 10.0.0.2");
}

// A reply without what differs between two answers of the same request:
// its timing (and so the length of its body).
struct Comparable {
  int status;
  std::string headers;
  json body;
  bool closed;  // after the reply
  bool operator==(const Comparable&) const = default;
};

std::ostream& operator<<(std::ostream& os, const Comparable& c) {
  return os << c.status << " closed " << c.closed << "\n" << c.headers << "\n" << c.body.dump();
}

Comparable Ask(int port, const std::string& target, const std::string& version, const std::string& headers,
               const std::string& body) {
  Raw client(port);
  client.Send("POST " + target + " " + version + "\r\nHost: x\r\nContent-Type: application/json\r\n" + headers +
              "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body);
  const RawReply reply = client.Read();
  json read = reply.Json();
  if (read.is_object()) read.erase("timing");
  const std::string without_length = std::regex_replace(reply.headers, std::regex("Content-Length: [0-9]+"), "");
  // Closed: a second request on the connection is not answered.
  client.Send("GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
  const bool closed = client.Read(std::chrono::milliseconds(2000)).status == 0;
  return {reply.status, without_length, read, closed};
}

TEST(HttpFrontTest, TheEstimateRouteAnswersAsTheLibraryDoesHeadBodyAndConnection) {
  ServerOptions options = testing::TestOptions();
  const std::string key = "direct-key-0123456789";
  options.access.keys = key;
  const std::unique_ptr<Server> server = testing::StartServer(options);
  ASSERT_TRUE(server);
  const testing::WalkFrames walk = testing::MakeWalkFrames(3);
  const std::string frames =
      json({{"width", 1920}, {"height", 1080}, {"frames", testing::FramesJson(walk, 0, 3)}}).dump();
  const std::string bearer = "Authorization: Bearer " + key + "\r\n";
  struct Case {
    const char* what;
    std::string version, headers, body;
  };
  const Case cases[] = {
      {"estimated", "HTTP/1.1", bearer, frames},
      {"closing", "HTTP/1.1", bearer + "Connection: close\r\n", frames},
      {"HTTP/1.0", "HTTP/1.0", bearer, frames},
      {"HTTP/1.0 kept alive", "HTTP/1.0", bearer + "Connection: Keep-Alive\r\n", frames},
      {"malformed JSON", "HTTP/1.1", bearer, "{\"frames\": ["},
      {"an empty body", "HTTP/1.1", bearer, ""},
      {"invalid keypoints", "HTTP/1.1", bearer, R"({"width": 640, "height": 480, "frames": [{"body": [1, 2]}]})"},
      {"without a key", "HTTP/1.1", "", frames},
      {"a wrong key", "HTTP/1.1", "Authorization: Bearer wrong-key-0123456789\r\n", frames},
      {"a key as a browser sends it", "HTTP/1.1", "Authorization: Basic dTpkaXJlY3Qta2V5LTAxMjM0NTY3ODk=\r\n", frames},
  };
  for (const Case& c : cases) {
    const Comparable direct = Ask(server->http_port(), "/v1/estimate", c.version, c.headers, c.body);
    const Comparable library = Ask(server->http_port(), "/v1/estimate?through=library", c.version, c.headers, c.body);
    EXPECT_NE(direct.status, 0) << c.what;
    EXPECT_EQ(direct, library) << c.what;
  }
  EXPECT_EQ(Ask(server->http_port(), "/v1/estimate", "HTTP/1.1", bearer, frames).status, 200);
  EXPECT_EQ(Ask(server->http_port(), "/v1/estimate", "HTTP/1.1", "", frames).status, 401);
  EXPECT_TRUE(Ask(server->http_port(), "/v1/estimate", "HTTP/1.0", bearer, frames).closed);
  const Comparable kept = Ask(server->http_port(), "/v1/estimate", "HTTP/1.1", bearer, frames);
  EXPECT_FALSE(kept.closed) << kept;
}

// The Keep-Alive header's max= is kept, whichever way the last request is answered.
TEST(HttpFrontTest, AConnectionCarriesTheRequestsItsKeepAliveHeaderAllowsAndTheLastIsAnsweredClosing) {
  ServerOptions options = testing::TestOptions();
  options.max_connections_per_client = 1;  // the connection told to close frees its slot before the reply
  const std::unique_ptr<Server> server = testing::StartServer(options);
  ASSERT_TRUE(server);
  const std::string health = "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n";
  const std::string estimate = testing::Post("/v1/estimate", "[");  // answered directly (400), cheaply
  // Each case from its own address: the limit is per address, and the previous case's connections may still be open.
  for (const auto& [what, request, last, from] : {std::tuple{"direct", estimate, health, "127.0.0.1"},
                                                  std::tuple{"library", health, estimate, "127.0.0.2"}}) {
    Raw client(server->http_port(), from);
    for (int i = 1; i < kRequestsPerConnection; ++i) {
      client.Send(request);
      const RawReply reply = client.Read();
      ASSERT_NE(reply.status, 0) << what << " request " << i;
      ASSERT_NE(reply.headers.find(", max=" + std::to_string(kRequestsPerConnection)), std::string::npos) << reply.headers;
      ASSERT_EQ(reply.headers.find("Connection: close"), std::string::npos) << what << " request " << i;
    }
    client.Send(last);
    const RawReply closing = client.Read();
    EXPECT_NE(closing.status, 0) << what;
    EXPECT_NE(closing.headers.find("Connection: close"), std::string::npos) << what << ": " << closing.headers;
    Raw next(server->http_port(), from);  // connected at once, as a client that was told to close does
    next.Send(health);
    EXPECT_EQ(next.Read().status, 200) << what << ": the next connection refused";
    client.Send(health);
    EXPECT_EQ(client.Read(std::chrono::milliseconds(2000)).status, 0) << what << ": answered past the last request";
  }
}

TEST(HttpFrontTest, DirectEstimatesAreCountedUnderTheirRouteAndKeepTheConnection) {
  const std::unique_ptr<Server> server = testing::StartServer(testing::TestOptions());
  ASSERT_TRUE(server);
  const testing::WalkFrames walk = testing::MakeWalkFrames(1);
  const std::string body = json({{"width", 1920}, {"height", 1080}, {"frames", testing::FramesJson(walk, 0, 1)}}).dump();
  Raw client(server->http_port());
  std::string five;
  for (int i = 0; i < 5; ++i) five += testing::Post("/v1/estimate", body);
  client.Send(five + testing::Post("/v1/estimate", "[") + "GET /metrics HTTP/1.1\r\nHost: x\r\n\r\n");
  for (int i = 0; i < 5; ++i) {
    const RawReply reply = client.Read();
    ASSERT_EQ(reply.status, 200) << "reply " << i;
    EXPECT_EQ(reply.Json()["frames"].size(), 1u);
  }
  EXPECT_EQ(client.Read().code(), "invalid_json");
  const std::string metrics = client.Read().body;
  EXPECT_NE(metrics.find("mocapnet_requests_total{protocol=\"http\",route=\"/v1/estimate\",code=\"200\"} 5"),
            std::string::npos)
      << metrics;
  EXPECT_NE(metrics.find("mocapnet_requests_total{protocol=\"http\",route=\"/v1/estimate\",code=\"400\"} 1"),
            std::string::npos);
}

}  // namespace
}  // namespace mocapnet::server
