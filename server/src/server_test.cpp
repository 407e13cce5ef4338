// End-to-end tests of the service: a real Server on loopback ephemeral
// ports, real HTTP (cpp-httplib client) and real ZeroMQ (DEALER) sockets.
#include "mocapnet/server/server.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <thread>
#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "mocapnet/bvh.h"
#include "mocapnet/estimator.h"
#include "mocapnet/refine.h"
#include "test_clients.h"

namespace mocapnet::server {
namespace {

using nlohmann::json;
using testing::Dealer;
using testing::Http;
using testing::HttpReply;
using testing::StartServer;
using testing::TestOptions;

json EstimateRequest(const testing::WalkFrames& walk, int first, int count) {
  return {{"width", 1920}, {"height", 1080}, {"frames", testing::FramesJson(walk, first, count)}};
}

std::string OpenSession(Http& http, double fps = 30) {
  const HttpReply r = http.Post("/v1/sessions", {{"width", 1920}, {"height", 1080}, {"fps", fps}});
  EXPECT_EQ(r.status, 201) << r.text;
  return r.body.value("session", "");
}

// The rows of every frame of a reply, in order.
std::vector<std::vector<double>> Rows(const json& reply) {
  std::vector<std::vector<double>> rows;
  for (const json& f : reply["frames"]) rows.push_back(f["row"].get<std::vector<double>>());
  return rows;
}

void ExpectBvhHasRows(const std::string& bvh, const std::vector<std::vector<double>>& rows, double fps) {
  Result<Motion> motion = ParseBvh(bvh, "session BVH");
  ASSERT_TRUE(motion.ok()) << motion.status().message();
  ASSERT_EQ(motion->frame_count(), static_cast<int>(rows.size()) + 1);  // + the T-pose
  EXPECT_NEAR(motion->frame_time, 1.0 / fps, 1e-7);
  for (size_t f = 0; f < rows.size(); ++f) {
    ASSERT_EQ(rows[f].size(), static_cast<size_t>(canonical::kChannelCount));
    for (int c = 0; c < canonical::kChannelCount; ++c) {
      ASSERT_NEAR(motion->frames(f + 1, c), rows[f][c], 1e-9) << "frame " << f << " channel " << c;
    }
  }
}

class ServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = StartServer(TestOptions()).release();
    walk_ = new testing::WalkFrames(testing::MakeWalkFrames(64));
  }
  static void TearDownTestSuite() {
    delete server_;
    delete walk_;
  }
  static Server* server_;
  static testing::WalkFrames* walk_;
};
Server* ServerTest::server_ = nullptr;
testing::WalkFrames* ServerTest::walk_ = nullptr;

TEST_F(ServerTest, HealthReadinessModelsAndSkeleton) {
  Http http(server_->http_port());
  EXPECT_EQ(http.Get("/healthz").body["status"], "alive");
  const HttpReply ready = http.Get("/readyz");
  EXPECT_EQ(ready.status, 200);
  EXPECT_EQ(ready.body["lambdas"], json({1.0, 2.0}));
  const HttpReply models = http.Get("/v1/models");
  ASSERT_EQ(models.body["models"].size(), 2u);
  EXPECT_EQ(models.body["default_lambda"], 1.0);
  for (const json& m : models.body["models"]) {
    EXPECT_GT(m["parameters"].get<long>(), 1000000);
    EXPECT_EQ(m["classes"].size(), 2u);
    EXPECT_EQ(m["armature"]["channels"], canonical::kChannelCount);
  }
  const HttpReply skeleton = http.Get("/v1/skeleton");
  ASSERT_EQ(skeleton.body["channels"].size(), static_cast<size_t>(canonical::kChannelCount));
  EXPECT_EQ(skeleton.body["hierarchy"].get<std::string>(), FormatBvhHierarchy(CanonicalArmature()));
}

TEST_F(ServerTest, EstimateGivesTheEstimatorsRowsRoundedAsInBvh) {
  Http http(server_->http_port());
  for (double lambda : {1.0, 2.0}) {
    json request = EstimateRequest(*walk_, 0, 6);
    request["lambda"] = lambda;
    const HttpReply r = http.Post("/v1/estimate", request);
    ASSERT_EQ(r.status, 200) << r.text;
    EXPECT_EQ(r.body["lambda"], lambda);
    ASSERT_EQ(r.body["frames"].size(), 6u);
    const Estimator estimator(*PoseModel::Load(std::string(MOCAPNET_SOURCE_DIR) + "/models/lambda-" +
                                               (lambda == 1.0 ? "1.0" : "2.0"), kServingWeights));
    Estimator::Workspace ws;
    for (int i = 0; i < 6; ++i) {
      const json& f = r.body["frames"][i];
      const PoseEstimate e = estimator.EstimateOne(*ToInternal(walk_->people[i], walk_->camera), &ws);
      EXPECT_EQ(f["result"], "ok");
      EXPECT_EQ(f["class"], estimator.model().classes()[e.class_index].name);
      const std::vector<double> row = f["row"].get<std::vector<double>>();
      ASSERT_EQ(row.size(), static_cast<size_t>(canonical::kChannelCount));
      for (int c = 0; c < canonical::kChannelCount; ++c) EXPECT_NEAR(row[c], e.channels[c], 0.5e-4 + 1e-9);
    }
    EXPECT_GE(r.body["timing"]["total_ms"].get<double>(), r.body["timing"]["estimate_ms"].get<double>());
  }
}

TEST_F(ServerTest, RefinedEstimatesAreTheRefinersRowsAndRecordTheirSettings) {
  Http http(server_->http_port());
  json request = EstimateRequest(*walk_, 0, 4);
  request["refine"] = {{"enabled", true}, {"iterations", 3}};
  const HttpReply r = http.Post("/v1/estimate", request);
  ASSERT_EQ(r.status, 200) << r.text;
  EXPECT_EQ(r.body["refine"]["enabled"], true);
  EXPECT_EQ(r.body["refine"]["iterations"], 3);
  const Estimator estimator(*PoseModel::Load(std::string(MOCAPNET_SOURCE_DIR) + "/models/lambda-1.0", kServingWeights));
  RefineOptions o;
  o.iterations = 3;
  const auto refiner = *Refiner::Create(o, *ReadChannelLimits(MOCAPNET_SOURCE_DIR "/models/channel-limits.json"));
  Estimator::Workspace ws;
  int changed = 0;
  for (int i = 0; i < 4; ++i) {
    const Keypoints2D points = *ToInternal(walk_->people[i], walk_->camera);
    PoseEstimate e = estimator.EstimateOne(points, &ws);
    const PoseEstimate network = e;
    refiner->Refine(points, walk_->camera, nullptr, &e);
    changed += e.channels != network.channels;
    const std::vector<double> row = r.body["frames"][i]["row"].get<std::vector<double>>();
    for (int c = 0; c < canonical::kChannelCount; ++c) EXPECT_NEAR(row[c], e.channels[c], 0.5e-4 + 1e-9);
  }
  EXPECT_GT(changed, 0);
  const HttpReply plain = http.Post("/v1/estimate", EstimateRequest(*walk_, 0, 1));
  EXPECT_EQ(plain.body["refine"]["enabled"], false);  // off unless asked

  const json frames = testing::FramesJson(*walk_, 0, 8);
  const json refine = {{"enabled", "on"}, {"temporal", 2}};
  const HttpReply bvh = http.Post("/v1/bvh", {{"width", 1920}, {"height", 1080}, {"frames", frames}, {"refine", refine}});
  ASSERT_EQ(bvh.status, 200) << bvh.text.substr(0, 300);
  const HttpReply opened = http.Post(
      "/v1/sessions", {{"width", 1920}, {"height", 1080}, {"temporal", {{"filter", "offline"}}}, {"refine", refine}});
  ASSERT_EQ(opened.status, 201) << opened.text;
  EXPECT_EQ(opened.body["refine"]["enabled"], true);
  EXPECT_EQ(opened.body["refine"]["temporal"], 2);
  EXPECT_NE(opened.body["refine_description"].get<std::string>().find("refine.temporal=2"), std::string::npos);
  const std::string id = opened.body["session"];
  ASSERT_EQ(http.Post("/v1/sessions/" + id + "/frames", {{"frames", json(frames.begin(), frames.begin() + 3)}}).status, 200);
  ASSERT_EQ(http.Post("/v1/sessions/" + id + "/frames", {{"frames", json(frames.begin() + 3, frames.end())}}).status, 200);
  EXPECT_TRUE(bvh.text == http.Get("/v1/sessions/" + id + "/bvh").text);  // refined in order, however split
  const HttpReply unrefined = http.Post("/v1/bvh", {{"width", 1920}, {"height", 1080}, {"frames", frames}});
  EXPECT_FALSE(unrefined.text == bvh.text);
  http.Delete("/v1/sessions/" + id);

  for (const json& bad : {json{{"iterations", 0}}, json("maybe"), json{{"speed", 1}}, json{{"loss", json::array()}}}) {
    json refused = EstimateRequest(*walk_, 0, 1);
    refused["refine"] = bad;
    const HttpReply e = http.Post("/v1/estimate", refused);
    EXPECT_EQ(e.status, 400) << bad.dump();
    EXPECT_EQ(e.body["error"]["code"], "invalid_request");
    EXPECT_NE(e.body["error"]["message"].get<std::string>().find("refine"), std::string::npos) << e.text;
  }
}

TEST_F(ServerTest, ProportionsAreAskedPerRequestRecordedAndAutoWaitsForTheWholeSequence) {
  Http http(server_->http_port());
  const json frames = testing::FramesJson(*walk_, 0, 48);
  const json factors = {1.0, 1.0, 1.0, 0.9, 0.9, 1.0, 1.1, 1.05};
  auto bvh = [&](const json& proportions) {
    json request = {{"width", 1920}, {"height", 1080}, {"frames", frames}, {"refine", true}};
    if (!proportions.is_null()) request["proportions"] = proportions;
    return http.Post("/v1/bvh", request);
  };
  const HttpReply off = bvh(nullptr), automatic = bvh("auto"), listed = bvh(factors);
  for (const HttpReply* r : {&off, &automatic, &listed}) ASSERT_EQ(r->status, 200) << r->text.substr(0, 300);
  EXPECT_EQ(off.header("X-Mocapnet-Proportions"), "off");  // the default
  EXPECT_TRUE(off.text == bvh("off").text);
  EXPECT_EQ(automatic.header("X-Mocapnet-Proportions").rfind("auto: spine=", 0), 0u)
      << automatic.header("X-Mocapnet-Proportions");
  EXPECT_EQ(listed.header("X-Mocapnet-Proportions"),
            "spine=1.000,neck=1.000,shoulder_width=1.000,upper_arm=0.900,forearm=0.900,hip_width=1.000,thigh=1.100,"
            "shin=1.050");
  EXPECT_FALSE(automatic.text == off.text);  // refined through other lengths: other channels
  EXPECT_FALSE(listed.text == off.text);

  // A session with the factors refines as /v1/bvh does, however the frames are split.
  const HttpReply opened = http.Post("/v1/sessions", {{"width", 1920}, {"height", 1080}, {"temporal", {{"filter", "offline"}}},
                                                      {"refine", true}, {"proportions", factors}});
  ASSERT_EQ(opened.status, 201) << opened.text;
  EXPECT_EQ(opened.body["proportions"], listed.header("X-Mocapnet-Proportions"));
  const std::string id = opened.body["session"];
  ASSERT_EQ(http.Post("/v1/sessions/" + id + "/frames", {{"frames", json(frames.begin(), frames.begin() + 5)}}).status, 200);
  ASSERT_EQ(http.Post("/v1/sessions/" + id + "/frames", {{"frames", json(frames.begin() + 5, frames.end())}}).status, 200);
  const HttpReply session_bvh = http.Get("/v1/sessions/" + id + "/bvh");
  EXPECT_TRUE(session_bvh.text == listed.text);
  EXPECT_EQ(session_bvh.header("X-Mocapnet-Proportions"), listed.header("X-Mocapnet-Proportions"));
  http.Delete("/v1/sessions/" + id);

  // "auto" in a session: the complete BVH is refined through the lengths
  // estimated from every frame, as /v1/bvh (and convert) does; the live rows
  // are not, so they do not depend on where the frames were split.
  const HttpReply auto_open = http.Post("/v1/sessions", {{"width", 1920}, {"height", 1080}, {"temporal", {{"filter", "offline"}}},
                                                         {"refine", true}, {"proportions", "auto"}});
  ASSERT_EQ(auto_open.status, 201) << auto_open.text;
  EXPECT_EQ(auto_open.body["proportions"], "auto");
  const std::string auto_id = auto_open.body["session"];
  const HttpReply first = http.Post("/v1/sessions/" + auto_id + "/frames", {{"frames", json(frames.begin(), frames.begin() + 7)}});
  ASSERT_EQ(http.Post("/v1/sessions/" + auto_id + "/frames", {{"frames", json(frames.begin() + 7, frames.end())}}).status, 200);
  const HttpReply auto_bvh = http.Get("/v1/sessions/" + auto_id + "/bvh");
  EXPECT_TRUE(auto_bvh.text == automatic.text);
  EXPECT_EQ(auto_bvh.header("X-Mocapnet-Proportions"), automatic.header("X-Mocapnet-Proportions"));
  http.Delete("/v1/sessions/" + auto_id);
  const HttpReply plain_open = http.Post("/v1/sessions", {{"width", 1920}, {"height", 1080}, {"temporal", {{"filter", "offline"}}},
                                                          {"refine", true}});
  const std::string plain_id = plain_open.body["session"];
  const HttpReply plain_first = http.Post("/v1/sessions/" + plain_id + "/frames", {{"frames", json(frames.begin(), frames.begin() + 7)}});
  EXPECT_EQ(first.body["frames"], plain_first.body["frames"]);  // live rows: through the armature's lengths
  http.Delete("/v1/sessions/" + plain_id);

  // Single frames take the factors too: the refiner's rows through those lengths.
  json estimate = EstimateRequest(*walk_, 0, 2);
  estimate["refine"] = true;
  estimate["proportions"] = factors;
  const HttpReply estimated = http.Post("/v1/estimate", estimate);
  ASSERT_EQ(estimated.status, 200) << estimated.text;
  EXPECT_EQ(estimated.body["proportions"], listed.header("X-Mocapnet-Proportions"));
  BodyProportions body;
  for (int k = 0; k < kProportionSegments; ++k) body.factors[k] = factors[k].get<double>();
  const auto refiner = *Refiner::Create(RefineOptions{}, *ReadChannelLimits(MOCAPNET_SOURCE_DIR "/models/channel-limits.json"), body);
  const Estimator estimator(*PoseModel::Load(std::string(MOCAPNET_SOURCE_DIR) + "/models/lambda-1.0", kServingWeights));
  Estimator::Workspace ws;
  const Keypoints2D points = *ToInternal(walk_->people[1], walk_->camera);
  PoseEstimate e = estimator.EstimateOne(points, &ws);
  refiner->Refine(points, walk_->camera, nullptr, &e);
  const std::vector<double> row = estimated.body["frames"][1]["row"].get<std::vector<double>>();
  for (int c = 0; c < canonical::kChannelCount; ++c) EXPECT_NEAR(row[c], e.channels[c], 0.5e-4 + 1e-9);

  struct Refusal {
    std::string path;
    json proportions;
    bool refine;
    std::string message;
  };
  const std::vector<Refusal> refusals = {
      {"/v1/estimate", "auto", true, "\"proportions\" \"auto\": the frames of /v1/estimate are independent"},
      {"/v1/bvh", "auto", false, "\"proportions\" auto changes only the refinement: it needs \"refine\" on"},
      {"/v1/bvh", json::array({1, 1}), true, "\"proportions\" has 2 factors, expected 8"},
      {"/v1/bvh", json::array({2, 1, 1, 1, 1, 1, 1, 1}), true, "proportions.spine must be in [0.5, 1.5], got 2"},
      {"/v1/bvh", json::array({1, "x", 1, 1, 1, 1, 1, 1}), true, "\"proportions\" [1] (neck) is \"x\", expected a number"},
      {"/v1/bvh", "tall", true, "\"proportions\" is \"tall\", expected \"off\", \"auto\" or an array of 8 factors"},
  };
  for (const Refusal& r : refusals) {
    json request = r.path == "/v1/estimate" ? EstimateRequest(*walk_, 0, 1)
                                            : json{{"width", 1920}, {"height", 1080}, {"frames", json(frames.begin(), frames.begin() + 2)}};
    if (r.path == "/v1/sessions") request.erase("frames");
    request["refine"] = r.refine;
    request["proportions"] = r.proportions;
    const HttpReply e = http.Post(r.path, request);
    EXPECT_EQ(e.status, 400) << r.path << " " << r.proportions.dump();
    EXPECT_EQ(e.body["error"]["code"], "invalid_request");
    EXPECT_NE(e.body["error"]["message"].get<std::string>().find(r.message), std::string::npos) << e.text;
  }
}

TEST_F(ServerTest, TheFloorIsAskedPerRequestRecordedAndRefusedForSingleFrames) {
  Http http(server_->http_port());
  const json frames = testing::FramesJson(*walk_, 0, 64);
  const json request = {{"width", 1920}, {"height", 1080}, {"frames", frames}, {"floor", true}};
  const HttpReply upright = http.Post("/v1/bvh", request);
  ASSERT_EQ(upright.status, 200) << upright.text.substr(0, 300);
  EXPECT_EQ(upright.header("X-Mocapnet-Floor").rfind("floor: pitch ", 0), 0u) << upright.header("X-Mocapnet-Floor");
  const HttpReply camera = http.Post("/v1/bvh", {{"width", 1920}, {"height", 1080}, {"frames", frames}});
  EXPECT_EQ(camera.header("X-Mocapnet-Floor"), "floor: off (camera frame)");  // off unless asked
  Result<Motion> on = ParseBvh(upright.text, "floor on"), off = ParseBvh(camera.text, "floor off");
  ASSERT_TRUE(on.ok() && off.ok());
  // Upright: the first frame's root above the origin; the camera frame keeps it ahead of the camera.
  EXPECT_NEAR(on->frames(1, 0), 0.0, 1e-3);
  EXPECT_NEAR(on->frames(1, 2), 0.0, 1e-3);
  EXPECT_GT(off->frames(1, 2), 1000.0);

  // A session with the floor records it, reports frames upright once it has 30, and its BVH is the one-shot file.
  const HttpReply opened = http.Post(
      "/v1/sessions", {{"width", 1920}, {"height", 1080}, {"temporal", {{"filter", "offline"}}}, {"floor", "on"}});
  ASSERT_EQ(opened.status, 201) << opened.text;
  EXPECT_EQ(opened.body["floor"], true);
  const std::string id = opened.body["session"];
  const HttpReply appended = http.Post("/v1/sessions/" + id + "/frames", {{"frames", frames}});
  ASSERT_EQ(appended.status, 200) << appended.text.substr(0, 300);
  const std::vector<std::vector<double>> live = Rows(appended.body);
  ASSERT_EQ(live.size(), 64u);
  const HttpReply plain = http.Post("/v1/sessions", {{"width", 1920}, {"height", 1080}, {"temporal", {{"filter", "offline"}}}});
  const std::string plain_id = plain.body["session"];
  const std::vector<std::vector<double>> camera_rows =
      Rows(http.Post("/v1/sessions/" + plain_id + "/frames", {{"frames", frames}}).body);
  http.Delete("/v1/sessions/" + plain_id);
  ASSERT_EQ(camera_rows.size(), 64u);
  EXPECT_EQ(live[28], camera_rows[28]) << "before the 30th frame, the camera frame";
  EXPECT_NE(live[29], camera_rows[29]) << "from the 30th frame on, upright";
  EXPECT_NEAR(live[63][1] - live[30][1], camera_rows[63][1] - camera_rows[30][1], 2000.0);  // finite, same scale
  const HttpReply session_bvh = http.Get("/v1/sessions/" + id + "/bvh");
  EXPECT_TRUE(session_bvh.text == upright.text);
  EXPECT_EQ(session_bvh.header("X-Mocapnet-Floor"), upright.header("X-Mocapnet-Floor"));
  http.Delete("/v1/sessions/" + id);

  // Over ZeroMQ the same file, the floor found in the reply.
  Dealer dealer(server_->zmq_endpoint());
  json zmq_request = request;
  zmq_request["op"] = "convert";
  zmq_request["id"] = 7;
  const json converted = dealer.Call(zmq_request);
  ASSERT_EQ(converted["status"], 200) << converted.dump().substr(0, 300);
  EXPECT_EQ(converted["floor"], upright.header("X-Mocapnet-Floor"));
  EXPECT_TRUE(converted["bvh"].get<std::string>() == upright.text);
  const json zmq_opened = dealer.Call({{"op", "session.open"}, {"id", 8}, {"width", 1920}, {"height", 1080}, {"floor", true}});
  EXPECT_EQ(zmq_opened["floor"], true) << zmq_opened.dump();
  dealer.Call({{"op", "session.close"}, {"id", 9}, {"session", zmq_opened["session"]}});

  // Single frames keep the camera frame; bad values are refused naming the field.
  json single = EstimateRequest(*walk_, 0, 1);
  single["floor"] = true;
  const HttpReply refused = http.Post("/v1/estimate", single);
  EXPECT_EQ(refused.status, 400);
  EXPECT_NE(refused.body["error"]["message"].get<std::string>().find("floor"), std::string::npos) << refused.text;
  single["floor"] = false;
  EXPECT_EQ(http.Post("/v1/estimate", single).status, 200);
  for (const json& bad : {json(3), json("maybe"), json::array()}) {
    json wrong = request;
    wrong["floor"] = bad;
    const HttpReply e = http.Post("/v1/bvh", wrong);
    EXPECT_EQ(e.status, 400) << bad.dump();
    EXPECT_EQ(e.body["error"]["code"], "invalid_request");
    EXPECT_NE(e.body["error"]["message"].get<std::string>().find("\"floor\""), std::string::npos) << e.text;
    const HttpReply o = http.Post("/v1/sessions", {{"width", 1920}, {"height", 1080}, {"floor", bad}});
    EXPECT_EQ(o.status, 400) << bad.dump();
  }
}

TEST_F(ServerTest, EstimateAcceptsOpenPoseDocumentsAndFramesWithoutPeople) {
  Http http(server_->http_port());
  json frames = json::array();
  frames.push_back({{"people", json::array()}});
  frames.push_back({{"people", {{{"pose_keypoints_2d", walk_->people[0].body},
                                 {"hand_left_keypoints_2d", walk_->people[0].left_hand},
                                 {"hand_right_keypoints_2d", walk_->people[0].right_hand}}}}});
  json few = testing::PersonJson(walk_->people[1]);
  for (size_t i = 0; i < few["body"].size(); ++i) {
    if (i / 3 != keypoints::kNeck && i / 3 != keypoints::kMidHip) few["body"][i] = 0;  // only 2 points seen
  }
  frames.push_back(few);
  const HttpReply r = http.Post("/v1/estimate", {{"width", 1920}, {"height", 1080}, {"frames", frames}});
  ASSERT_EQ(r.status, 200) << r.text;
  EXPECT_EQ(r.body["frames"][0]["result"], "no_person");
  EXPECT_TRUE(r.body["frames"][0]["row"].is_null());
  EXPECT_EQ(r.body["frames"][1]["result"], "ok");
  EXPECT_EQ(r.body["frames"][2]["result"], "too_few_points");
  EXPECT_TRUE(r.body["frames"][2]["row"].is_null());
}

TEST_F(ServerTest, ASessionReturnsACompleteBvhWithEveryFrameInOrder) {
  Http http(server_->http_port());
  const std::string id = OpenSession(http, 25);
  ASSERT_FALSE(id.empty());
  std::vector<std::vector<double>> rows;
  for (int k = 0; k < 4; ++k) {
    json append = {{"frames", testing::FramesJson(*walk_, 7 * k, 7)}};
    if (k == 2) append["frames"].push_back({{"people", json::array()}});  // a frame without a person
    const HttpReply r = http.Post("/v1/sessions/" + id + "/frames", append);
    ASSERT_EQ(r.status, 200) << r.text;
    EXPECT_EQ(r.body["first_frame"], static_cast<int>(rows.size()));
    for (const auto& row : Rows(r.body)) rows.push_back(row);
    EXPECT_EQ(r.body["total_frames"], static_cast<int>(rows.size()));
  }
  EXPECT_EQ(rows[21], rows[20]);  // the frame without a person holds the previous pose
  const HttpReply bvh = http.Get("/v1/sessions/" + id + "/bvh");
  ASSERT_EQ(bvh.status, 200);
  EXPECT_EQ(bvh.header("Content-Type"), "application/x-bvh");
  EXPECT_NE(bvh.header("Content-Disposition").find(".bvh\""), std::string::npos);
  ExpectBvhHasRows(bvh.text, rows, 25);

  const HttpReply closed = http.Delete("/v1/sessions/" + id);
  EXPECT_EQ(closed.body["frames"], 29);
  const HttpReply after = http.Get("/v1/sessions/" + id + "/bvh");
  EXPECT_EQ(after.status, 404);
  EXPECT_EQ(after.body["error"]["code"], "unknown_session");
}

TEST_F(ServerTest, OneShotConversionEqualsASessionOfTheSameFrames) {
  Http http(server_->http_port());
  json frames = testing::FramesJson(*walk_, 3, 9);
  frames.insert(frames.begin(), json::object({{"people", json::array()}}));  // leading frame without a person
  const json request = {{"width", 1920}, {"height", 1080}, {"fps", 24}, {"frames", frames}};
  const HttpReply bvh = http.Post("/v1/bvh", request);  // smoothed offline by default, as mocapnet convert
  ASSERT_EQ(bvh.status, 200) << bvh.text.substr(0, 300);
  EXPECT_EQ(bvh.header("Content-Type"), "application/x-bvh");
  EXPECT_NE(bvh.header("X-Mocapnet-Temporal").find("filter=offline"), std::string::npos);

  for (const char* mode : {"offline", "causal", "off"}) {
    json one_shot = request;
    one_shot["temporal"] = {{"filter", mode}};
    const HttpReply expected = http.Post("/v1/bvh", one_shot);
    const HttpReply opened =
        http.Post("/v1/sessions", {{"width", 1920}, {"height", 1080}, {"fps", 24}, {"temporal", {{"filter", mode}}}});
    ASSERT_EQ(opened.status, 201) << opened.text;
    EXPECT_EQ(opened.body["temporal"]["filter"], mode);
    const std::string id = opened.body["session"];
    ASSERT_EQ(http.Post("/v1/sessions/" + id + "/frames", {{"frames", json(frames.begin(), frames.begin() + 4)}}).status, 200);
    ASSERT_EQ(http.Post("/v1/sessions/" + id + "/frames", {{"frames", json(frames.begin() + 4, frames.end())}}).status, 200);
    EXPECT_TRUE(expected.text == http.Get("/v1/sessions/" + id + "/bvh").text) << mode;
    if (std::string(mode) == "offline") {
      EXPECT_TRUE(expected.text == bvh.text);
    }
    if (std::string(mode) == "off") {
      EXPECT_FALSE(expected.text == bvh.text);  // the filter does something
    }
    http.Delete("/v1/sessions/" + id);
  }

  Dealer dealer(server_->zmq_endpoint());
  json over_zmq = request;
  over_zmq["op"] = "convert";
  EXPECT_TRUE(dealer.Call(over_zmq)["bvh"] == bvh.text);

  json bad = request;
  bad["temporal"] = {{"filter.beta", -1}};
  const HttpReply refused = http.Post("/v1/bvh", bad);
  EXPECT_EQ(refused.status, 400);
  EXPECT_NE(refused.body["error"]["message"].get<std::string>().find("filter.beta"), std::string::npos) << refused.text;
}

TEST_F(ServerTest, TheBundledExampleConvertsAndFormBodiesAreExplained) {
  std::ifstream in(MOCAPNET_SOURCE_DIR "/proto/examples/walk-request.json");
  const std::string body((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(body.size(), 8192u);
  Http http(server_->http_port());
  const HttpReply bvh = http.PostText("/v1/bvh", body);
  ASSERT_EQ(bvh.status, 200) << bvh.text.substr(0, 300);
  Result<Motion> motion = ParseBvh(bvh.text, "example BVH");
  ASSERT_TRUE(motion.ok()) << motion.status().message();
  EXPECT_EQ(motion->frame_count(), 121);

  httplib::Client form("127.0.0.1", server_->http_port());  // curl --data's default content type
  const auto refused = form.Post("/v1/bvh", body, "application/x-www-form-urlencoded");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 413);
  EXPECT_NE(refused->body.find("Content-Type: application/json"), std::string::npos) << refused->body;
}

TEST_F(ServerTest, ConcurrentSessionsFromManyThreadsKeepTheirFramesInOrder) {
  constexpr int kThreads = 8, kAppends = 12;
  std::vector<std::thread> threads;
  std::vector<std::string> failures(kThreads);
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      Http http(server_->http_port());
      const std::string id = OpenSession(http);
      std::vector<std::vector<double>> rows;
      for (int k = 0; k < kAppends; ++k) {
        // Each thread walks its own way through the frames.
        const HttpReply r = http.Post("/v1/sessions/" + id + "/frames",
                                      {{"frames", testing::FramesJson(*walk_, 5 * t + 3 * k, 1 + k % 3)}});
        if (r.status != 200) {
          failures[t] = r.text;
          return;
        }
        for (const auto& row : Rows(r.body)) rows.push_back(row);
      }
      ExpectBvhHasRows(http.Get("/v1/sessions/" + id + "/bvh").text, rows, 30);
      http.Delete("/v1/sessions/" + id);
    });
  }
  for (std::thread& t : threads) t.join();
  for (int t = 0; t < kThreads; ++t) EXPECT_EQ(failures[t], "") << "thread " << t;
}

TEST_F(ServerTest, BadRequestsGetAJsonErrorNamingTheProblem) {
  Http http(server_->http_port());
  struct Case {
    std::string path, body;
    int status;
    std::string code, message_part;
  };
  const std::string frame = testing::PersonJson(walk_->people[0]).dump();
  const std::string sized = R"("width": 1920, "height": 1080, )";
  json wrong_count = testing::PersonJson(walk_->people[0]);
  wrong_count["body"].push_back(0.5);
  const std::vector<Case> cases = {
      {"/v1/estimate", "{\"width\": 19", 400, "invalid_json", "malformed JSON at byte"},
      {"/v1/estimate", "[1, 2]", 400, "invalid_request", "must be a JSON object"},
      {"/v1/estimate", "{\"height\": 1080, \"frame\": " + frame + "}", 400, "invalid_request", "missing field \"width\""},
      {"/v1/estimate", "{\"width\": -640, \"height\": 1080, \"frame\": " + frame + "}", 400, "invalid_request",
       "\"width\" is -640"},
      {"/v1/estimate", "{" + sized + "\"frame\": " + wrong_count.dump() + "}", 400, "invalid_keypoints",
       "frame body: has 76 values"},
      {"/v1/estimate", "{" + sized + "\"frame\": {\"body\": [1e999, 2, 1]}}", 400, "invalid_json",
       "number overflow parsing '1e999'"},
      {"/v1/estimate", "{" + sized + "\"frame\": {\"body\": [NaN, 2, 1]}}", 400, "invalid_json", "invalid literal"},
      {"/v1/estimate", "{" + sized + "\"lambda\": 3.0, \"frame\": " + frame + "}", 400, "unknown_lambda",
       "no model for lambda 3.0 (loaded: 1.0, 2.0)"},
      {"/v1/estimate", R"({"width": 1920, "height": 1080})", 400, "invalid_request", "missing field \"frames\""},
      {"/v1/sessions", "{\"width\": 640, \"height\": 480, \"fps\": 0}", 400, "invalid_request", "\"fps\" is 0"},
      {"/v1/estimate", "{" + sized + "\"camera\": {\"fov\": 0}, \"frame\": " + frame + "}", 400, "invalid_request",
       "camera: fov 0 is outside [1, 179] degrees"},
      {"/v1/bvh", "{" + sized + "\"camera\": {\"fx\": 1000}, \"frame\": " + frame + "}", 400, "invalid_request",
       "camera: without \"fov\", fx, fy, cx and cy are all needed: missing field \"fy\""},
      {"/v1/estimate", "{" + sized + "\"coordinates\": \"cm\", \"frame\": " + frame + "}", 400, "invalid_request",
       "\"coordinates\" is \"cm\", expected \"auto\", \"normalized\" or \"pixels\""},
      {"/v1/sessions", "{\"width\": 640, \"height\": 480, \"camera\": {\"fov\": 200}}", 400, "invalid_request",
       "camera: fov 200 is outside [1, 179] degrees"},
      {"/v1/estimate", "{" + sized + "\"format\": \"coco133\", \"frame\": " + frame + "}", 400, "invalid_request",
       "\"format\" is \"coco133\", expected one of \"body25\", \"coco18\", \"coco17\", \"internal\", \"halpe26\", "
       "\"coco-wholebody\", \"mediapipe33\""},
      {"/v1/sessions/0123abcd/frames", "{\"frame\": " + frame + "}", 404, "unknown_session", "no session 0123abcd"},
      {"/v1/nothing", "{}", 404, "not_found", "no route POST /v1/nothing"},
  };
  for (const Case& c : cases) {
    const HttpReply r = http.PostText(c.path, c.body);
    EXPECT_EQ(r.status, c.status) << c.path << " " << c.body.substr(0, 80) << " -> " << r.text;
    EXPECT_EQ(r.body["error"]["code"], c.code) << r.text;
    EXPECT_NE(r.body["error"]["message"].get<std::string>().find(c.message_part), std::string::npos) << r.text;
  }
  // The metrics count what was refused, by route and error code, and the batches run.
  EXPECT_EQ(http.Post("/v1/estimate", EstimateRequest(*walk_, 0, 1)).status, 200);
  const std::string metrics = http.Get("/metrics").text;
  EXPECT_NE(metrics.find("mocapnet_request_errors_total{protocol=\"http\",route=\"/v1/estimate\",error=\"invalid_json\"}"),
            std::string::npos);
  EXPECT_NE(metrics.find("mocapnet_batch_frames_bucket{lambda=\"1.0\",le=\"+Inf\"}"), std::string::npos);
}

TEST(ServerLimits, SizesCountsSessionsExpiryAndOrderAreEnforced) {
  ServerOptions options = TestOptions();
  options.max_body_bytes = 64 * 1024;
  options.max_frames_per_request = 4;
  options.sessions.max_sessions = 2;
  options.sessions.max_frames = 6;
  options.sessions.idle_timeout = std::chrono::seconds(1);
  options.reorder_wait = std::chrono::milliseconds(100);
  std::unique_ptr<Server> server = StartServer(options);
  ASSERT_TRUE(server);
  const testing::WalkFrames walk = testing::MakeWalkFrames(8);
  Http http(server->http_port());

  std::string big = "{\"pad\": \"" + std::string(70 * 1024, 'x') + "\"}";
  HttpReply r = http.PostText("/v1/estimate", big);
  EXPECT_EQ(r.status, 413);
  EXPECT_EQ(r.body["error"]["code"], "body_too_large");

  r = http.Post("/v1/estimate", EstimateRequest(walk, 0, 5));
  EXPECT_EQ(r.status, 413);
  EXPECT_EQ(r.body["error"]["code"], "too_many_frames");

  const std::string a = OpenSession(http), b = OpenSession(http);
  r = http.Post("/v1/sessions", {{"width", 640}, {"height", 480}});
  EXPECT_EQ(r.status, 503);
  EXPECT_EQ(r.body["error"]["code"], "too_many_sessions");
  EXPECT_EQ(r.header("Retry-After"), "1");

  r = http.Post("/v1/sessions/" + a + "/frames", {{"frames", testing::FramesJson(walk, 0, 4)}, {"first_frame", 0}});
  EXPECT_EQ(r.status, 200) << r.text;
  r = http.Post("/v1/sessions/" + a + "/frames", {{"frames", testing::FramesJson(walk, 0, 1)}, {"first_frame", 2}});
  EXPECT_EQ(r.status, 409);
  EXPECT_EQ(r.body["error"]["code"], "already_appended");
  r = http.Post("/v1/sessions/" + a + "/frames", {{"frames", testing::FramesJson(walk, 0, 1)}, {"first_frame", 5}});
  EXPECT_EQ(r.status, 409);
  EXPECT_NE(r.body["error"]["message"].get<std::string>().find("did not arrive within 100 ms"), std::string::npos);
  r = http.Post("/v1/sessions/" + a + "/frames", {{"frames", testing::FramesJson(walk, 0, 3)}});
  EXPECT_EQ(r.status, 413);
  EXPECT_EQ(r.body["error"]["code"], "session_full");
  EXPECT_EQ(http.Post("/v1/sessions/" + a + "/frames", {{"frames", testing::FramesJson(walk, 4, 2)}}).status, 200);

  // A proposed id (a load balancer's): used when well-formed and free.
  ASSERT_TRUE(http.Delete("/v1/sessions/" + a).status == 200);
  const std::string chosen = "0123456789abcdef0123456789abcdef";
  r = http.Post("/v1/sessions", {{"width", 640}, {"height", 480}, {"session", chosen}});
  EXPECT_EQ(r.status, 201) << r.text;
  EXPECT_EQ(r.body["session"], chosen);
  ASSERT_EQ(http.Delete("/v1/sessions/" + chosen).status, 200);
  r = http.Post("/v1/sessions", {{"width", 640}, {"height", 480}, {"session", "../etc"}});
  EXPECT_EQ(r.status, 400);
  EXPECT_NE(r.body["error"]["message"].get<std::string>().find("not 32 lowercase hex digits"), std::string::npos);

  // Expiry: b is idle from now on; the reaper runs every second. Watched
  // through the metrics, since a request to b would keep it alive.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (http.Get("/metrics").text.find("mocapnet_sessions_expired_total 0") != std::string::npos &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const HttpReply expired = http.Get("/v1/sessions/" + b + "/bvh");
  EXPECT_EQ(expired.status, 410);
  EXPECT_EQ(expired.body["error"]["code"], "session_expired");
}

TEST_F(ServerTest, ZeroMqEstimateEchoesIdsAndPipelines) {
  Dealer dealer(server_->zmq_endpoint());
  json request = EstimateRequest(*walk_, 0, 2);
  request["op"] = "estimate";
  request["id"] = "first";
  const json one = dealer.Call(request);
  EXPECT_EQ(one["id"], "first");
  EXPECT_EQ(one["status"], 200);
  ASSERT_EQ(one["frames"].size(), 2u);

  Http http(server_->http_port());
  const HttpReply over_http = http.Post("/v1/estimate", EstimateRequest(*walk_, 0, 2));
  EXPECT_EQ(one["frames"], over_http.body["frames"]);  // the same answer on both protocols

  constexpr int kPipelined = 40;
  for (int i = 0; i < kPipelined; ++i) {
    json r = EstimateRequest(*walk_, i, 1);
    r["op"] = "estimate";
    r["id"] = i;
    dealer.Send(r);
  }
  std::vector<int> seen(kPipelined, 0);
  for (int i = 0; i < kPipelined; ++i) {
    const json reply = dealer.Receive();
    ASSERT_EQ(reply["status"], 200) << reply.dump();
    const int id = reply["id"].get<int>();
    ASSERT_GE(id, 0);
    ASSERT_LT(id, kPipelined);
    ++seen[id];
    const json alone = http.Post("/v1/estimate", EstimateRequest(*walk_, id, 1)).body;
    EXPECT_EQ(reply["frames"], alone["frames"]) << "reply " << id;
  }
  EXPECT_EQ(seen, std::vector<int>(kPipelined, 1));
}

// The names /proc gives this process's threads (the server runs in it).
std::multiset<std::string> ThreadNames() {
  std::multiset<std::string> names;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream comm(task.path() / "comm");
    std::string name;
    if (std::getline(comm, name)) names.insert(name);
  }
  return names;
}

TEST_F(ServerTest, EveryServerThreadIsNamedForItsRoleSoProfilesTellThemApart) {
  Http http(server_->http_port());
  ASSERT_EQ(http.Post("/v1/estimate", EstimateRequest(*walk_, 0, 1)).status, 200);  // an HTTP connection's thread
  const std::multiset<std::string> names = ThreadNames();
  for (const char* role : {"mn-http-accept", "mn-http-conn", "mn-zmq-io", "mn-zmq-work", "mn-reaper"}) {
    EXPECT_GE(names.count(role), 1u) << role;
  }
  EXPECT_EQ(names.count("mn-estimate"), static_cast<size_t>(TestOptions().batching.workers) * 2)
      << "a batching worker pool per lambda";
}

TEST_F(ServerTest, ZeroMqSessionWithPipelinedNumberedAppends) {
  Dealer dealer(server_->zmq_endpoint());
  const json opened = dealer.Call({{"op", "session.open"}, {"id", 1}, {"width", 1920}, {"height", 1080}, {"fps", 60}});
  ASSERT_EQ(opened["status"], 201) << opened.dump();
  const std::string id = opened["session"];
  constexpr int kAppends = 30;
  for (int k = 0; k < kAppends; ++k) {
    dealer.Send({{"op", "session.append"},
                 {"id", k},
                 {"session", id},
                 {"first_frame", 2 * k},
                 {"frames", testing::FramesJson(*walk_, 2 * k, 2)}});
  }
  std::map<int, json> replies;
  for (int k = 0; k < kAppends; ++k) {
    json r = dealer.Receive();
    ASSERT_EQ(r["status"], 200) << r.dump();
    replies[r["id"].get<int>()] = r;
  }
  std::vector<std::vector<double>> rows;
  for (int k = 0; k < kAppends; ++k) {
    EXPECT_EQ(replies[k]["first_frame"], 2 * k);
    for (const auto& row : Rows(replies[k])) rows.push_back(row);
  }
  const json bvh = dealer.Call({{"op", "session.bvh"}, {"id", "b"}, {"session", id}});
  ASSERT_EQ(bvh["status"], 200);
  ExpectBvhHasRows(bvh["bvh"].get<std::string>(), rows, 60);
  const json closed = dealer.Call({{"op", "session.close"}, {"id", "c"}, {"session", id}});
  EXPECT_EQ(closed["frames"], 2 * kAppends);
}

TEST_F(ServerTest, ZeroMqBadMessagesGetErrorReplies) {
  Dealer dealer(server_->zmq_endpoint());
  json r = dealer.Call({{"op", "fly"}, {"id", 5}});
  EXPECT_EQ(r["id"], 5);
  EXPECT_EQ(r["status"], 400);
  EXPECT_NE(r["error"]["message"].get<std::string>().find("unknown op \"fly\""), std::string::npos);
  dealer.SendParts({"{\"op\": \"estimate\", "});
  r = dealer.Receive();
  EXPECT_EQ(r["error"]["code"], "invalid_json");
  dealer.SendParts({"{\"op\": \"health\"}", "an extra part"});
  r = dealer.Receive();
  EXPECT_EQ(r["error"]["code"], "invalid_message");
  r = dealer.Call({{"op", "session.append"}, {"id", 6}});
  EXPECT_NE(r["error"]["message"].get<std::string>().find("needs a \"session\""), std::string::npos);
  r = dealer.Call({{"op", "session.bvh"}, {"session", "feed"}});
  EXPECT_EQ(r["status"], 404);
  EXPECT_TRUE(r["id"].is_null());
  r = dealer.Call({{"op", "health"}, {"id", {{"any", "json"}}}});
  EXPECT_EQ(r["id"], json({{"any", "json"}}));
  EXPECT_EQ(r["status"], 200);
  r = dealer.Call({{"op", "health"}, {"id", std::string(300, 'x')}});
  EXPECT_NE(r["error"]["message"].get<std::string>().find("\"id\" is longer than 256 bytes"), std::string::npos);
  // Found with fuzz/service_fuzz.cpp (which crashes on it without the
  // fix): measuring an id nested a million levels deep by dumping it
  // overflowed the worker's stack and killed the server.
  for (const char* field : {"id", "format"}) {
    constexpr int kDepth = 1000000;
    dealer.SendParts({"{\"op\": \"estimate\", \"" + std::string(field) + "\": " + std::string(kDepth, '[') +
                      std::string(kDepth, ']') + "}"});
    r = dealer.Receive();
    EXPECT_EQ(r["status"], 400) << field;
    EXPECT_NE(r["error"]["message"].get<std::string>().find("nested deeper than 64 levels"), std::string::npos) << field;
  }
  EXPECT_EQ(dealer.Call({{"op", "health"}})["status"], 200);
}

// Hardening round 2, found by an adversarial client: a "format" nested
// 60,000 arrays deep was dumped into its error message, recursing once per
// level, and the stack overflow killed the server (HTTP and ZeroMQ alike).
TEST_F(ServerTest, DeeplyNestedFieldsAreRefusedWithoutRecursion) {
  Http http(server_->http_port());
  constexpr int kDepth = 60000;
  const std::string nested = std::string(kDepth, '[') + std::string(kDepth, ']');
  for (const std::string path : {"/v1/estimate", "/v1/bvh", "/v1/sessions"}) {
    const HttpReply r = http.PostText(path, R"({"width": 1920, "height": 1080, "format": )" + nested + "}");
    EXPECT_EQ(r.status, 400) << path;
    EXPECT_EQ(r.body["error"]["code"], "invalid_json") << r.text.substr(0, 200);
    EXPECT_NE(r.body["error"]["message"].get<std::string>().find("nested deeper than 64 levels"), std::string::npos);
  }
  // Nesting within the bound reaches the field check, which describes the value without printing it.
  const HttpReply shallow = http.PostText("/v1/estimate", R"({"width": 1920, "height": 1080, "format": )" +
                                                              std::string(60, '[') + std::string(60, ']') + "}");
  EXPECT_EQ(shallow.status, 400);
  EXPECT_NE(shallow.body["error"]["message"].get<std::string>().find("\"format\" is an array of 1 values"),
            std::string::npos)
      << shallow.text;
  Dealer dealer(server_->zmq_endpoint());
  dealer.SendParts({R"({"op": "estimate", "width": 1920, "height": 1080, "format": )" + nested + "}"});
  EXPECT_EQ(dealer.Receive()["error"]["code"], "invalid_json");
  EXPECT_EQ(http.Get("/healthz").status, 200);
}

// A browser cannot send a Bearer key by itself (the viewer's page and its
// event stream): it answers the Basic challenge with the key as password.
TEST(ServerAccess, ABrowserPresentsTheKeyAsTheBasicPassword) {
  ServerOptions options = TestOptions();
  const std::string key = "k3y-0123456789abcdef";
  options.access.keys = key;
  std::unique_ptr<Server> server = StartServer(options);
  ASSERT_TRUE(server);
  httplib::Client http("127.0.0.1", server->http_port());
  http.set_read_timeout(20);
  // The header as a browser writes it, with any user name (the scheme's case does not matter).
  const auto basic = [](const std::string& encoded) { return httplib::Headers{{"Authorization", "Basic " + encoded}}; };
  EXPECT_EQ(http.Get("/v1/models", basic("dmlld2VyOmszeS0wMTIzNDU2Nzg5YWJjZGVm"))->status, 200);  // viewer:key
  EXPECT_EQ(http.Get("/v1/models", basic("OmszeS0wMTIzNDU2Nzg5YWJjZGVm"))->status, 200);  // :key
  EXPECT_EQ(http.Get("/v1/models", {{"Authorization", "basic eDprM3ktMDEyMzQ1Njc4OWFiY2RlZg=="}})->status, 200);  // x:key
  EXPECT_EQ(http.Get("/v1/models", basic("dmlld2VyOmszeS0wMTIzNDU2Nzg5YWJjZGVmeA=="))->status, 401);  // viewer:keyx
  EXPECT_EQ(http.Get("/v1/models", basic("azN5LTAxMjM0NTY3ODlhYmNkZWY="))->status, 401);  // key, no colon: no password
  EXPECT_EQ(http.Get("/v1/models", basic("%%%not-base64"))->status, 401);
  http.set_basic_auth("someone", key);  // what cpp-httplib's own client sends
  EXPECT_EQ(http.Get("/v1/models")->status, 200);
  http.set_basic_auth("", "");
  const auto r = http.Get("/v1/models");
  EXPECT_EQ(r->status, 401);
  EXPECT_EQ(r->get_header_value("WWW-Authenticate", 1), "Basic realm=\"mocapnet\"");
}

TEST(ServerAccess, KeysRatesAndPerClientSessionLimits) {
  ServerOptions options = TestOptions();
  const std::string key = "k3y-0123456789abcdef", other = "second-key-0123456789";
  options.access.keys = key + "," + other;
  options.access.rate_per_second = 1;
  options.access.burst = 6;
  options.sessions.max_per_client = 1;
  std::unique_ptr<Server> server = StartServer(options);
  ASSERT_TRUE(server);
  httplib::Client http("127.0.0.1", server->http_port());
  http.set_read_timeout(20);

  EXPECT_EQ(http.Get("/healthz")->status, 200);  // probes need no key
  EXPECT_EQ(http.Get("/readyz")->status, 200);
  auto r = http.Get("/v1/models");
  EXPECT_EQ(r->status, 401);
  EXPECT_EQ(r->get_header_value("WWW-Authenticate", 0), "Bearer realm=\"mocapnet\"");
  EXPECT_EQ(r->get_header_value("WWW-Authenticate", 1), "Basic realm=\"mocapnet\"");
  EXPECT_NE(r->body.find("an API key is required"), std::string::npos);
  r = http.Get("/v1/models", {{"Authorization", "Bearer " + key + "x"}});
  EXPECT_EQ(r->status, 401);
  EXPECT_NE(r->body.find("unknown API key"), std::string::npos);
  EXPECT_EQ(r->body.find(key), std::string::npos);  // keys never echoed

  const httplib::Headers mine = {{"Authorization", "Bearer " + key}}, theirs = {{"Authorization", "Bearer " + other}};
  const std::string open = R"({"width": 640, "height": 480})";
  EXPECT_EQ(http.Post("/v1/sessions", mine, open, "application/json")->status, 201);
  r = http.Post("/v1/sessions", mine, open, "application/json");  // one session per client
  EXPECT_EQ(r->status, 429);
  EXPECT_NE(r->body.find("too_many_client_sessions"), std::string::npos);
  EXPECT_EQ(http.Post("/v1/sessions", theirs, open, "application/json")->status, 201);  // another client's own

  // The burst of 6 is used up (3 above, 3 more here); then 429 with Retry-After.
  int limited = 0;
  std::string retry_after;
  for (int i = 0; i < 6; ++i) {
    r = http.Get("/v1/models", mine);
    if (r->status == 429) {
      ++limited;
      retry_after = r->get_header_value("Retry-After");
    }
  }
  EXPECT_GE(limited, 2);
  EXPECT_EQ(retry_after, "1");
  EXPECT_EQ(http.Get("/v1/models", theirs)->status, 200);  // rates are per client

  Dealer dealer(server->zmq_endpoint());
  json reply = dealer.Call({{"op", "models"}, {"id", 1}});
  EXPECT_EQ(reply["status"], 401);
  reply = dealer.Call({{"op", "models"}, {"id", 2}, {"key", other}});
  EXPECT_EQ(reply["status"], 200);
  EXPECT_EQ(dealer.Call({{"op", "health"}})["status"], 200);
}

TEST(ServerAccess, BehindATrustedProxyClientsAreTheirForwardedAddresses) {
  ServerOptions options = TestOptions();
  options.sessions.max_per_client = 1;
  options.trust_forwarded_for = true;
  std::unique_ptr<Server> server = StartServer(options);
  ASSERT_TRUE(server);
  httplib::Client http("127.0.0.1", server->http_port());
  const std::string open = R"({"width": 640, "height": 480})";
  auto from = [](const char* address) { return httplib::Headers{{"X-Forwarded-For", address}}; };
  EXPECT_EQ(http.Post("/v1/sessions", from("10.0.0.1"), open, "application/json")->status, 201);
  EXPECT_EQ(http.Post("/v1/sessions", from("10.0.0.2, 10.9.9.9"), open, "application/json")->status, 201);
  EXPECT_EQ(http.Post("/v1/sessions", from("10.0.0.1"), open, "application/json")->status, 429);
}

TEST(ServerShutdown, DrainingRefusesNewSessionsButServesTheRest) {
  std::unique_ptr<Server> server = StartServer(TestOptions());
  ASSERT_TRUE(server);
  Http http(server->http_port());
  const std::string id = http.Post("/v1/sessions", {{"width", 640}, {"height", 480}}).body["session"];
  server->Drain();
  EXPECT_EQ(http.Get("/readyz").status, 503);
  const HttpReply refused = http.Post("/v1/sessions", {{"width", 640}, {"height", 480}});
  EXPECT_EQ(refused.status, 503);
  EXPECT_EQ(refused.header("Retry-After"), "1");
  EXPECT_EQ(http.Get("/v1/sessions/" + id + "/bvh").status, 200);  // open sessions go on
}

TEST(ServerShutdown, StopFinishesRequestsInFlight) {
  ServerOptions options = TestOptions();
  options.batching.max_wait_us = 200000;  // requests sit in the batcher when Stop() comes
  options.batching.max_batch_frames = 1000;
  std::unique_ptr<Server> server = StartServer(options);
  ASSERT_TRUE(server);
  const testing::WalkFrames walk = testing::MakeWalkFrames(4);
  std::vector<int> statuses(6, 0);
  std::vector<std::thread> clients;
  for (size_t i = 0; i < statuses.size(); ++i) {
    clients.emplace_back([&, i] {
      httplib::Client c("127.0.0.1", server->http_port());
      c.set_read_timeout(20);
      const auto r = c.Post("/v1/estimate", EstimateRequest(walk, 0, 2).dump(), "application/json");
      statuses[i] = r ? r->status : -1;
    });
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  server->Stop();
  for (std::thread& t : clients) t.join();
  for (int s : statuses) EXPECT_EQ(s, 200);
  httplib::Client late("127.0.0.1", server->http_port());
  late.set_connection_timeout(2);
  EXPECT_FALSE(late.Get("/healthz"));  // no longer listening
}

}  // namespace
}  // namespace mocapnet::server
