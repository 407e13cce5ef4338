// The ZeroMQ front's I/O thread and its asynchronous estimates (zmq_front.h),
// against a real Server on loopback: many requests in flight on one DEALER,
// sessions in order among them, probes answered while estimates compute.
#include "zmq_front.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <string>
#include <vector>

#include "mocapnet/bvh.h"
#include "mocapnet/armature.h"
#include "test_clients.h"

namespace mocapnet::server {
namespace {

using nlohmann::json;
using testing::Dealer;
using testing::StartServer;
using testing::TestOptions;

json Estimate(const testing::WalkFrames& walk, int first, int count) {
  return {{"op", "estimate"}, {"width", 1920}, {"height", 1080}, {"frames", testing::FramesJson(walk, first, count)}};
}

// One compute worker and one ZeroMQ worker: far fewer threads than requests.
ServerOptions FewThreads() {
  ServerOptions options = TestOptions();
  options.zmq_threads = 1;
  options.batching.workers = 1;
  return options;
}

TEST(ZmqFront, ManyEstimatesInFlightOnOneDealerAreAllAnsweredWithTheirIds) {
  const std::unique_ptr<Server> server = StartServer(FewThreads());
  ASSERT_TRUE(server);
  const testing::WalkFrames walk = testing::MakeWalkFrames(16);
  Dealer dealer(server->zmq_endpoint());
  std::vector<json> alone;  // each frame estimated by itself
  for (int f = 0; f < 16; ++f) alone.push_back(dealer.Call(Estimate(walk, f, 1))["frames"]);

  // More than the estimate window (2 batches of 64 frames), ids of every JSON kind.
  constexpr int kRequests = 400;
  auto id_of = [](int i) -> json {
    if (i % 3 == 0) return i;
    if (i % 3 == 1) return "request-" + std::to_string(i);
    return json{{"n", i}, {"tags", {"a", i}}};
  };
  for (int i = 0; i < kRequests; ++i) {
    json r = Estimate(walk, i % 16, 1);
    r["id"] = id_of(i);
    dealer.Send(r);
  }
  std::map<std::string, int> answered;
  for (int i = 0; i < kRequests; ++i) {
    const json reply = dealer.Receive();
    ASSERT_EQ(reply["status"], 200) << reply.dump();
    ++answered[reply["id"].dump()];
    const int n = reply["id"].is_object() ? reply["id"]["n"].get<int>()
                  : reply["id"].is_number() ? reply["id"].get<int>()
                                            : std::stoi(reply["id"].get<std::string>().substr(8));
    EXPECT_EQ(reply["id"], id_of(n));
    EXPECT_EQ(reply["frames"], alone[n % 16]) << "request " << n;  // batched with others, the same answer
  }
  EXPECT_EQ(answered.size(), static_cast<size_t>(kRequests));  // each id once
  for (const auto& [id, times] : answered) EXPECT_EQ(times, 1) << id;
}

// Replies made on other threads (a batch's, on the compute worker; another
// op's, on a ZeroMQ worker) wake the I/O thread at once rather than waiting
// for its poll to time out (kPollMs): a round of back-to-back requests takes
// a few milliseconds, not a timeout.
TEST(ZmqFront, RepliesMadeOnOtherThreadsAreSentWithoutWaitingForThePollTimeout) {
  const std::unique_ptr<Server> server = StartServer(FewThreads());
  ASSERT_TRUE(server);
  const testing::WalkFrames walk = testing::MakeWalkFrames(4);
  Dealer dealer(server->zmq_endpoint());
  std::vector<double> rounds_ms;
  for (int round = 0; round < 15; ++round) {
    const auto start = std::chrono::steady_clock::now();
    for (int f = 0; f < 4; ++f) dealer.Send(Estimate(walk, f, 1));  // batched together: the worker replies
    dealer.Send({{"op", "models"}});                                  // a ZeroMQ worker replies
    for (int i = 0; i < 5; ++i) ASSERT_EQ(dealer.Receive()["status"], 200);
    rounds_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(rounds_ms.begin(), rounds_ms.end());
  EXPECT_LT(rounds_ms[rounds_ms.size() / 2], ZmqFront::kPollMs * 0.8) << "the median round, ms";
}

TEST(ZmqFront, AReqSocketGetsItsEstimateBackInItsEnvelope) {
  const std::unique_ptr<Server> server = StartServer(FewThreads());
  ASSERT_TRUE(server);
  const testing::WalkFrames walk = testing::MakeWalkFrames(2);
  zmq::context_t context;
  zmq::socket_t req(context, zmq::socket_type::req);
  req.set(zmq::sockopt::linger, 0);
  req.set(zmq::sockopt::rcvtimeo, 20000);
  req.connect(server->zmq_endpoint());
  json request = Estimate(walk, 0, 2);
  request["id"] = "req";
  for (int i = 0; i < 3; ++i) {  // a REQ socket refuses a reply without its delimiter: each would fail
    req.send(zmq::buffer(request.dump()), zmq::send_flags::none);
    zmq::message_t reply;
    ASSERT_TRUE(req.recv(reply)) << "no reply within the timeout";
    const json got = json::parse(reply.to_string());
    EXPECT_EQ(got["id"], "req");
    EXPECT_EQ(got["status"], 200);
    EXPECT_EQ(got["frames"].size(), 2u);
  }
}

TEST(ZmqFront, ASessionsAppendsSentBackToBackAmongEstimatesAreAppliedInOrder) {
  ServerOptions options = FewThreads();
  options.zmq_threads = 3;  // appends may start on different workers
  const std::unique_ptr<Server> server = StartServer(options);
  ASSERT_TRUE(server);
  const testing::WalkFrames walk = testing::MakeWalkFrames(64);
  Dealer dealer(server->zmq_endpoint());
  const json opened = dealer.Call({{"op", "session.open"}, {"width", 1920}, {"height", 1080}, {"fps", 30}});
  ASSERT_EQ(opened["status"], 201) << opened.dump();
  const std::string session = opened["session"];
  constexpr int kAppends = 32;
  for (int k = 0; k < kAppends; ++k) {
    dealer.Send({{"op", "session.append"},
                 {"id", k},
                 {"session", session},
                 {"first_frame", 2 * k},
                 {"frames", testing::FramesJson(walk, 2 * k, 2)}});
    json estimate = Estimate(walk, k, 1);
    estimate["id"] = "estimate-" + std::to_string(k);
    dealer.Send(estimate);
  }
  std::map<int, json> appended;
  for (int i = 0; i < 2 * kAppends; ++i) {
    json reply = dealer.Receive();
    ASSERT_EQ(reply["status"], 200) << reply.dump();
    if (reply["id"].is_number()) appended[reply["id"].get<int>()] = reply;
  }
  ASSERT_EQ(appended.size(), static_cast<size_t>(kAppends));
  std::vector<std::vector<double>> rows;
  for (int k = 0; k < kAppends; ++k) {
    EXPECT_EQ(appended[k]["first_frame"], 2 * k);
    for (const json& f : appended[k]["frames"]) rows.push_back(f["row"].get<std::vector<double>>());
  }
  const json bvh = dealer.Call({{"op", "session.bvh"}, {"session", session}});
  ASSERT_EQ(bvh["status"], 200);
  Result<Motion> motion = ParseBvh(bvh["bvh"].get<std::string>(), "session BVH");
  ASSERT_TRUE(motion.ok()) << motion.status().message();
  ASSERT_EQ(motion->frame_count(), static_cast<int>(rows.size()) + 1);  // + the T-pose
  for (size_t f = 0; f < rows.size(); ++f) {
    for (int c = 0; c < canonical::kChannelCount; ++c) {
      ASSERT_NEAR(motion->frames(f + 1, c), rows[f][c], 1e-9) << "frame " << f << " channel " << c;
    }
  }
}

TEST(ZmqFront, ASlowEstimateDoesNotHoldAHealthProbeOnTheSameSocket) {
  const std::unique_ptr<Server> server = StartServer(FewThreads());
  ASSERT_TRUE(server);
  const testing::WalkFrames walk = testing::MakeWalkFrames(1024);
  Dealer dealer(server->zmq_endpoint());
  json slow = Estimate(walk, 0, 1024);  // a forward pass of 1024 frames, on the only worker
  slow["id"] = "slow";
  dealer.Send(slow);
  dealer.Send({{"op", "health"}, {"id", "health"}});
  const json first = dealer.Receive();
  EXPECT_EQ(first["id"], "health");  // before: behind the estimate on the one worker
  EXPECT_EQ(first["status"], 200);
  const json second = dealer.Receive();
  EXPECT_EQ(second["id"], "slow");
  EXPECT_EQ(second["frames"].size(), 1024u);
}

}  // namespace
}  // namespace mocapnet::server
