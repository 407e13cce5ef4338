// Event streams (GET /v1/sessions/{id}/events) against a real server: a
// follower gets every appended frame's row in order; a reader that does not
// keep up loses frames but never slows appends or other followers; the
// number of streams is bounded; a missing session gets the JSON error. And
// the caller's list of sessions (GET /v1/sessions).
#include <gtest/gtest.h>

#include <thread>

#include "events.h"
#include "raw_client.h"
#include "schema_check.h"
#include "test_clients.h"

namespace mocapnet::server {
namespace {

using nlohmann::json;
using testing::Http;
using testing::Raw;

struct Event {
  std::string type;
  json data;
};

// The Server-Sent Events of `text` (a stream's body, chunked framing removed).
std::vector<Event> ParseEvents(const std::string& text) {
  std::vector<Event> out;
  for (size_t at = 0, end; (end = text.find("\n\n", at)) != std::string::npos; at = end + 2) {
    Event e;
    std::string block = text.substr(at, end - at);
    for (size_t line = 0, next; line < block.size(); line = next + 1) {
      next = block.find('\n', line);
      if (next == std::string::npos) next = block.size();
      const std::string l = block.substr(line, next - line);
      if (l.starts_with("event: ")) e.type = l.substr(7);
      if (l.starts_with("data: ")) e.data = json::parse(l.substr(6));
    }
    if (!e.type.empty()) out.push_back(std::move(e));
  }
  return out;
}

// The body of a chunked HTTP reply as far as it arrived (head and framing removed).
std::string Dechunk(const std::string& reply) {
  std::string body;
  size_t at = reply.find("\r\n\r\n");
  if (at == std::string::npos) return body;
  for (at += 4;;) {
    const size_t line = reply.find("\r\n", at);
    if (line == std::string::npos) break;
    const size_t size = std::stoul(reply.substr(at, line - at), nullptr, 16);
    if (size == 0 || line + 2 + size > reply.size()) {
      body += reply.substr(line + 2, std::min(size, reply.size() - line - 2));
      break;
    }
    body += reply.substr(line + 2, size);
    at = line + 2 + size + 2;
  }
  return body;
}

std::vector<int> FrameNumbers(const std::vector<Event>& events) {
  std::vector<int> frames;
  for (const Event& e : events) {
    if (e.type == "frame") frames.push_back(e.data["frame"].get<int>());
  }
  return frames;
}

int Skipped(const std::vector<Event>& events) {
  int skipped = 0;
  for (const Event& e : events) {
    if (e.type == "skipped") skipped += e.data["frames"].get<int>();
  }
  return skipped;
}

std::string EventsRequest(const std::string& id) {
  return "GET /v1/sessions/" + id + "/events HTTP/1.1\r\nHost: x\r\nAccept: text/event-stream\r\n\r\n";
}

class EventsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = testing::StartServer(testing::TestOptions());
    ASSERT_TRUE(server_);
  }
  std::string Open(Http& http) {
    const testing::HttpReply opened = http.Post("/v1/sessions", {{"width", 1920}, {"height", 1080}});
    EXPECT_EQ(opened.status, 201);
    return opened.body.value("session", "");
  }
  // A raw follower of `id` whose first event (the session) has arrived.
  std::unique_ptr<Raw> Follow(const std::string& id, int receive_buffer = 0) {
    auto raw = std::make_unique<Raw>(server_->http_port(), "127.0.0.1", receive_buffer);
    EXPECT_TRUE(raw->Send(EventsRequest(id)));
    raw->ReadUntil([](const std::string& s) { return s.find("event: session") != std::string::npos; },
                   std::chrono::seconds(10));
    return raw;
  }
  std::unique_ptr<Server> server_;
  testing::WalkFrames walk_ = testing::MakeWalkFrames(8);
};

TEST_F(EventsTest, AFollowerGetsEveryAppendedFramesRowInOrder) {
  Http http(server_->http_port());
  const std::string id = Open(http);
  http.Post("/v1/sessions/" + id + "/frames", {{"frames", testing::FramesJson(walk_, 0, 2)}});
  std::unique_ptr<Raw> follower = Follow(id);
  const testing::HttpReply appended = http.Post("/v1/sessions/" + id + "/frames", {{"frames", testing::FramesJson(walk_, 2, 3)}});
  ASSERT_EQ(appended.status, 200);
  const std::string& got = follower->ReadUntil(
      [](const std::string& s) { return FrameNumbers(ParseEvents(Dechunk(s))).size() >= 3; }, std::chrono::seconds(10));
  EXPECT_NE(got.find("Content-Type: text/event-stream"), std::string::npos) << got.substr(0, 300);
  const std::vector<Event> events = ParseEvents(Dechunk(got));
  ASSERT_GE(events.size(), 4u);
  // First the session as it stood when the stream opened, then the frames appended after.
  EXPECT_EQ(events[0].type, "session");
  EXPECT_EQ(events[0].data["frames"], 2);
  EXPECT_EQ(events[0].data["session"], id);
  testing::SchemaChecker schemas(MOCAPNET_SOURCE_DIR "/proto/schemas");
  for (const Event& e : events) EXPECT_EQ(schemas.Check(e.data, "session-events.schema.json"), "") << e.data.dump();
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(events[1 + k].type, "frame");
    EXPECT_EQ(events[1 + k].data["frame"], 2 + k);
    EXPECT_EQ(events[1 + k].data["row"], appended.body["frames"][k]["row"]) << "frame " << 2 + k;
  }
}

TEST_F(EventsTest, AnAllPeopleSessionsEventsGiveEveryPersonOfTheFrame) {
  Http http(server_->http_port());
  const testing::HttpReply opened = http.Post("/v1/sessions", {{"width", 1920}, {"height", 1080}, {"people", "all"}});
  ASSERT_EQ(opened.status, 201);
  const std::string id = opened.body["session"];
  std::unique_ptr<Raw> follower = Follow(id);
  json frames = json::array();
  for (int f = 0; f < 6; ++f) {
    json left = testing::PersonJson(walk_.people[f % 4]), right = testing::PersonJson(walk_.people[(f + 1) % 4]);
    for (size_t i = 0; i < right["body"].size(); i += 3) right["body"][i] = right["body"][i].get<double>() + 600;
    frames.push_back({{"people", {left, right}}});
  }
  const testing::HttpReply appended = http.Post("/v1/sessions/" + id + "/frames", {{"frames", frames}});
  ASSERT_EQ(appended.status, 200);
  const std::string& got = follower->ReadUntil(
      [](const std::string& s) { return FrameNumbers(ParseEvents(Dechunk(s))).size() >= 6; }, std::chrono::seconds(10));
  const std::vector<Event> events = ParseEvents(Dechunk(got));
  ASSERT_EQ(events.size(), 7u);
  testing::SchemaChecker schemas(MOCAPNET_SOURCE_DIR "/proto/schemas");
  for (int f = 0; f < 6; ++f) {
    const json& data = events[1 + f].data;
    EXPECT_EQ(schemas.Check(data, "session-events.schema.json"), "") << data.dump().substr(0, 300);
    EXPECT_EQ(data["people"], appended.body["frames"][f]["people"]) << "frame " << f;
  }
  EXPECT_EQ(events[6].data["people"].size(), 2u);
}

TEST_F(EventsTest, ASlowReaderSkipsFramesAndSlowsNeitherAppendsNorOtherFollowers) {
  Http http(server_->http_port());
  const std::string id = Open(http);
  // A reader with a 4 KiB window that reads nothing while frames are appended.
  std::unique_ptr<Raw> slow = Follow(id, 4096);
  std::unique_ptr<Raw> fast = Follow(id);
  constexpr int kAppends = 20, kPerAppend = 30, kFrames = kAppends * kPerAppend;
  std::vector<int> fast_frames;
  // Whether the last frame's event arrived whole.
  auto has_last = [&](const std::string& s) {
    const std::vector<int> frames = FrameNumbers(ParseEvents(Dechunk(s)));
    return !frames.empty() && frames.back() == kFrames - 1;
  };
  std::thread reader([&] {
    const std::string& got = fast->ReadUntil(has_last, std::chrono::seconds(60));
    fast_frames = FrameNumbers(ParseEvents(Dechunk(got)));
  });
  int appended = 0;
  for (int a = 0; a < kAppends; ++a) {
    appended += http.Post("/v1/sessions/" + id + "/frames", {{"frames", testing::FramesJson(walk_, a, kPerAppend)}})
                    .status == 200;
  }
  reader.join();
  EXPECT_EQ(appended, kAppends);
  // The follower that keeps up got every frame, in order, none skipped.
  ASSERT_EQ(fast_frames.size(), static_cast<size_t>(kFrames));
  for (int f = 0; f < kFrames; ++f) ASSERT_EQ(fast_frames[f], f);

  // The slow reader, reading at last: early frames (what the sockets held),
  // a "skipped" count, then the latest frames (what its queue held).
  const std::string& got = slow->ReadUntil(has_last, std::chrono::seconds(10));
  const std::vector<Event> events = ParseEvents(Dechunk(got));
  const std::vector<int> frames = FrameNumbers(events);
  const int skipped = Skipped(events);
  EXPECT_GT(skipped, 0);
  // Its queue, the batch its writer holds (at most a queue's worth) and the sockets' buffers (~50 events each).
  EXPECT_LE(frames.size(), 2 * kEventQueueFrames + 100u) << "more frames than its queue and buffers hold";
  EXPECT_EQ(static_cast<int>(frames.size()) + skipped, kFrames);
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(frames.back(), kFrames - 1);
  EXPECT_TRUE(std::is_sorted(frames.begin(), frames.end()));
}

TEST_F(EventsTest, TheStreamEndsWhenTheSessionCloses) {
  Http http(server_->http_port());
  const std::string id = Open(http);
  std::unique_ptr<Raw> follower = Follow(id);
  EXPECT_EQ(http.Delete("/v1/sessions/" + id).status, 200);
  const std::string& got = follower->ReadUntil(
      [](const std::string& s) { return s.find("\r\n0\r\n\r\n") != std::string::npos; }, std::chrono::seconds(10));
  const std::vector<Event> events = ParseEvents(Dechunk(got));
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back().type, "end");
  testing::SchemaChecker schemas(MOCAPNET_SOURCE_DIR "/proto/schemas");
  EXPECT_EQ(schemas.Check(events.back().data, "session-events.schema.json"), "");
}

TEST_F(EventsTest, AMissingSessionGetsTheJsonError) {
  Raw raw(server_->http_port());
  ASSERT_TRUE(raw.Send(EventsRequest("0123456789abcdef0123456789abcdef")));
  const testing::RawReply reply = raw.Read();
  EXPECT_EQ(reply.status, 404);
  EXPECT_EQ(reply.code(), "unknown_session") << reply.body;
  EXPECT_NE(reply.headers.find("application/json"), std::string::npos) << reply.headers;
}

TEST_F(EventsTest, StreamsBeyondTheLimitAreRefusedAndTheirSlotsComeBack) {
  ServerOptions options = testing::TestOptions();
  options.max_event_streams = 2;
  server_ = testing::StartServer(options);
  ASSERT_TRUE(server_);
  Http http(server_->http_port());
  const std::string id = Open(http);
  std::unique_ptr<Raw> a = Follow(id), b = Follow(id);
  Raw third(server_->http_port());
  ASSERT_TRUE(third.Send(EventsRequest(id)));
  const testing::RawReply refused = third.Read();
  EXPECT_EQ(refused.status, 503);
  EXPECT_EQ(refused.code(), "too_many_streams") << refused.body;
  EXPECT_NE(refused.headers.find("Retry-After: 1"), std::string::npos);
  // A follower that hangs up gives its slot back (its writer notices within a wait slice).
  a.reset();
  testing::RawReply again;
  for (int attempt = 0; attempt < 50 && again.status != 200; ++attempt) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    Raw next(server_->http_port());
    next.Send(EventsRequest(id));
    again = next.Read(std::chrono::milliseconds(2000));
    if (again.status == 0) again.status = 200;  // a stream's head came, its body keeps streaming
  }
  EXPECT_EQ(again.status, 200);
}

TEST_F(EventsTest, TheSessionListHoldsTheCallersSessionsOnly) {
  Http http(server_->http_port());
  const std::string mine = Open(http);
  http.Post("/v1/sessions/" + mine + "/frames", {{"frames", testing::FramesJson(walk_, 0, 3)}});
  // Another client (another loopback address) opens its own.
  Raw other(server_->http_port(), "127.0.0.2");
  ASSERT_TRUE(other.Send(testing::Post("/v1/sessions", R"({"width": 640, "height": 480})")));
  const testing::RawReply theirs = other.Read();
  ASSERT_EQ(theirs.status, 201);
  const json list = http.Get("/v1/sessions").body;
  ASSERT_EQ(list["sessions"].size(), 1u) << list.dump();
  EXPECT_EQ(list["sessions"][0]["session"], mine);
  EXPECT_EQ(list["sessions"][0]["frames"], 3);
  EXPECT_EQ(list["sessions"][0]["people"], "main");
}

}  // namespace
}  // namespace mocapnet::server
