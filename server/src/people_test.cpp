// Several people in one stream, end to end (issue 22): a real Server on
// loopback, real HTTP and ZeroMQ sockets, and the scenes `mocapnet synth
// --scene` and `track-eval` render (offline/scenes.h). The server's output
// is compared byte for byte with the core path `mocapnet convert` runs
// (TrackSequence, EstimateSequences).
#include <gtest/gtest.h>

#include <algorithm>

#include "mocapnet/bvh.h"
#include "mocapnet/multi_person.h"
#include "mocapnet/offline/procedural.h"
#include "mocapnet/offline/scenes.h"
#include "mocapnet/pose_model.h"
#include "request.h"
#include "test_clients.h"

namespace mocapnet::server {
namespace {

using nlohmann::json;
using testing::Dealer;
using testing::Http;
using testing::HttpReply;

constexpr int kFrames = 60;

Scene RenderTestScene(SceneLayout layout, int people, bool detector_ids) {
  static const PoseLibrary library = ProceduralWalkLibrary(120);
  SceneOptions options;
  options.layout = layout;
  options.frames = kFrames;
  options.shuffle = true;  // detectors keep no order
  options.detector_ids = detector_ids;
  const int clips = static_cast<int>(library.clip_first_pose.size());
  std::vector<int> chosen;
  for (int p = 0; p < people; ++p) chosen.push_back(p % clips);
  Result<Scene> scene = RenderScene(library, chosen, options);
  EXPECT_TRUE(scene.ok()) << scene.status().message();
  return std::move(*scene);
}

// A scene frame as a request frame: OpenPose's person objects, or the
// request's own ({"body": ...}) when `body_fields`.
json FrameJson(const KeypointFrame& frame, bool body_fields) {
  json people = json::array();
  for (const DetectedPerson& p : frame.people) {
    if (body_fields) {
      json person = testing::PersonJson(p);
      if (p.detector_id >= 0) person["person_id"] = p.detector_id;
      people.push_back(person);
    } else {
      people.push_back({{"person_id", json::array({p.detector_id})},
                        {"pose_keypoints_2d", p.body},
                        {"hand_left_keypoints_2d", p.left_hand},
                        {"hand_right_keypoints_2d", p.right_hand}});
    }
  }
  return {{"people", people}};
}

std::vector<json> Chunks(const Scene& scene, bool body_fields) {
  std::vector<json> chunks;
  const int sizes[] = {7, 13, 1, 19};  // several requests of uneven sizes
  for (int at = 0, i = 0; at < kFrames; ++i) {
    const int n = std::min(sizes[i % 4], kFrames - at);
    json frames = json::array();
    for (int f = at; f < at + n; ++f) frames.push_back(FrameJson(scene.frames[f], body_fields));
    chunks.push_back(frames);
    at += n;
  }
  return chunks;
}

// What `mocapnet convert --people all|main --refine off` writes for the
// scene, through the core API: per person (or the main one) its BVH text.
struct Expected {
  TrackedSequence tracked;
  std::vector<std::string> bvh;  // by person k (rank), or the one main file
};

Expected CorePath(const Scene& scene, bool all, FilterMode filter) {
  static const std::shared_ptr<const PoseModel> model = *PoseModel::Load(MOCAPNET_SOURCE_DIR "/models/lambda-1.0", kServingWeights);
  const Estimator estimator(model);
  Expected out;
  out.tracked = *TrackSequence(scene.frames, scene.camera, keypoints::kDefaultConfidenceThreshold, TrackerOptions{}, "scene");
  std::vector<PersonFrames> people;
  if (all) {
    for (int id : out.tracked.people) people.push_back(out.tracked.track_frames[id]);
  } else {
    people.push_back(out.tracked.main_frames);
  }
  TemporalOptions temporal;
  temporal.filter = filter;
  Result<std::vector<SequenceMotion>> motions = EstimateSequences(estimator, temporal, 30, people);
  EXPECT_TRUE(motions.ok()) << motions.status().message();
  for (const SequenceMotion& m : *motions) out.bvh.push_back(FormatBvh(m.Finish()));
  return out;
}

// Frames whose main-performer output shows another performer than the frame before that showed one.
int MainSwitches(const Scene& scene, const TrackedSequence& tracked) {
  int switches = 0, last = -1;
  for (size_t f = 0; f < tracked.main.size(); ++f) {
    if (tracked.main[f] < 0) continue;
    const int performer = scene.performer[f][tracked.main[f]];
    switches += last >= 0 && performer != last;
    last = performer;
  }
  return switches;
}

class PeopleTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { server_ = testing::StartServer(testing::TestOptions()).release(); }
  static void TearDownTestSuite() { delete server_; }
  static Server* server_;
};
Server* PeopleTest::server_ = nullptr;

json OpenRequest(const char* people, const char* filter) {
  return {{"width", 1920}, {"height", 1080}, {"fps", 30}, {"people", people}, {"temporal", {{"filter", filter}}}};
}

TEST_F(PeopleTest, AnAllSessionGivesEveryPersonTheBvhConvertWritesForIt) {
  const Scene scene = RenderTestScene(SceneLayout::kApart, 2, false);
  const Expected expected = CorePath(scene, true, FilterMode::kOffline);
  ASSERT_EQ(expected.bvh.size(), 2u) << "two performers apart are two tracks";
  Http http(server_->http_port());
  const HttpReply opened = http.Post("/v1/sessions", OpenRequest("all", "offline"));
  ASSERT_EQ(opened.status, 201) << opened.text;
  EXPECT_EQ(opened.body["people"], "all");
  const std::string id = opened.body["session"];
  int frame = 0;
  for (const json& chunk : Chunks(scene, false)) {
    const HttpReply r = http.Post("/v1/sessions/" + id + "/frames", {{"frames", chunk}});
    ASSERT_EQ(r.status, 200) << r.text.substr(0, 300);
    ASSERT_EQ(r.body["frames"].size(), chunk.size());
    for (const json& f : r.body["frames"]) {  // every tracked detection of the frame, by person id
      ASSERT_EQ(f["people"].size(), scene.frames[frame].people.size()) << "frame " << frame;
      for (const json& p : f["people"]) {
        EXPECT_EQ(p["result"], "ok");
        EXPECT_EQ(p["row"].size(), 132u);
      }
      ++frame;
    }
  }

  const HttpReply listed = http.Get("/v1/sessions/" + id + "/people");
  ASSERT_EQ(listed.status, 200) << listed.text;
  EXPECT_EQ(listed.body["frames"], kFrames);
  ASSERT_EQ(listed.body["people"].size(), expected.tracked.people.size()) << listed.text;
  for (size_t k = 0; k < expected.tracked.people.size(); ++k) {
    const TrackInfo& info = expected.tracked.tracks[expected.tracked.people[k]];
    const json& person = listed.body["people"][k];
    EXPECT_EQ(person["person"], info.id);
    EXPECT_EQ(person["first_frame"], info.first_frame);
    EXPECT_EQ(person["last_frame"], info.last_frame);
    EXPECT_EQ(person["observed_frames"], info.observed);
    const HttpReply bvh = http.Get("/v1/sessions/" + id + "/bvh?person=" + std::to_string(info.id));
    ASSERT_EQ(bvh.status, 200) << bvh.text.substr(0, 300);
    EXPECT_EQ(bvh.header("Content-Type"), "application/x-bvh");
    EXPECT_NE(bvh.header("Content-Disposition").find("-person-" + std::to_string(info.id) + ".bvh"), std::string::npos);
    EXPECT_TRUE(bvh.text == expected.bvh[k]) << "person " << k << " differs from convert's person-" << k << ".bvh";
  }

  // The one-shot conversion of the same frames gives the same files.
  json frames = json::array();
  for (const KeypointFrame& f : scene.frames) frames.push_back(FrameJson(f, true));
  const json convert = {{"width", 1920}, {"height", 1080}, {"people", "all"}, {"frames", frames}};
  const HttpReply one_shot = http.Post("/v1/bvh", convert);
  ASSERT_EQ(one_shot.status, 200) << one_shot.text.substr(0, 300);
  ASSERT_EQ(one_shot.body["people"].size(), expected.bvh.size());
  for (size_t k = 0; k < expected.bvh.size(); ++k) {
    EXPECT_TRUE(one_shot.body["people"][k]["bvh"] == expected.bvh[k]) << "person " << k;
  }
  EXPECT_TRUE(one_shot.body["main_person"].is_number());
  http.Delete("/v1/sessions/" + id);
}

TEST_F(PeopleTest, AMainSessionFollowsOnePerformerAsConvertDoes) {
  for (const bool ids : {false, true}) {
    // Three performers apart: the most confident person of each frame (the
    // server's single-person choice before tracking) changes between them.
    const Scene scene = RenderTestScene(SceneLayout::kApart, 3, ids);
    int per_frame_switches = 0, last = -1;
    for (size_t f = 0; f < scene.frames.size(); ++f) {
      const int chosen = SelectMainPerson(scene.frames[f]);
      if (chosen < 0) continue;
      per_frame_switches += last >= 0 && scene.performer[f][chosen] != last;
      last = scene.performer[f][chosen];
    }
    EXPECT_GT(per_frame_switches, 0) << "a scene in which choosing frame by frame switches performers";
    const Expected expected = CorePath(scene, false, FilterMode::kCausal);
    ASSERT_EQ(MainSwitches(scene, expected.tracked), 0);
    Http http(server_->http_port());
    const HttpReply opened = http.Post("/v1/sessions", {{"width", 1920}, {"height", 1080}, {"fps", 30}});
    ASSERT_EQ(opened.status, 201) << opened.text;
    EXPECT_EQ(opened.body["people"], "main") << "the default";
    const std::string id = opened.body["session"];
    for (const json& chunk : Chunks(scene, ids)) {
      const HttpReply r = http.Post("/v1/sessions/" + id + "/frames", {{"frames", chunk}});
      ASSERT_EQ(r.status, 200) << r.text.substr(0, 300);
      ASSERT_EQ(r.body["frames"].size(), chunk.size()) << "one result per frame, as before";
    }
    const HttpReply bvh = http.Get("/v1/sessions/" + id + "/bvh");
    ASSERT_EQ(bvh.status, 200);
    EXPECT_TRUE(bvh.text == expected.bvh[0]) << "the session's BVH differs from convert's main performer (ids " << ids << ")";
    const HttpReply listed = http.Get("/v1/sessions/" + id + "/people");
    ASSERT_EQ(listed.status, 200);
    EXPECT_EQ(listed.body["main_person"], listed.body["first_main_person"]) << "the main performer never changed";
    EXPECT_EQ(listed.body["people"].size(), 3u) << listed.text;
    http.Delete("/v1/sessions/" + id);
  }
}

TEST_F(PeopleTest, ZeroMqSessionsAndConversionsGiveEveryPerson) {
  const Scene scene = RenderTestScene(SceneLayout::kApart, 2, true);
  const Expected expected = CorePath(scene, true, FilterMode::kCausal);
  ASSERT_EQ(expected.bvh.size(), 2u);
  Dealer dealer(server_->zmq_endpoint());
  json open = OpenRequest("all", "causal");
  open["op"] = "session.open";
  const json opened = dealer.Call(open);
  ASSERT_EQ(opened["status"], 201) << opened.dump();
  const std::string id = opened["session"];
  int first = 0, sent = 0;
  for (const json& chunk : Chunks(scene, true)) {  // pipelined, numbered
    dealer.Send({{"op", "session.append"}, {"id", sent++}, {"session", id}, {"first_frame", first}, {"frames", chunk}});
    first += static_cast<int>(chunk.size());
  }
  for (int i = 0; i < sent; ++i) {
    const json r = dealer.Receive();
    ASSERT_EQ(r["status"], 200) << r.dump().substr(0, 300);
  }
  const json people = dealer.Call({{"op", "session.people"}, {"session", id}});
  ASSERT_EQ(people["status"], 200) << people.dump();
  ASSERT_EQ(people["people"].size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    const int person = expected.tracked.people[k];
    EXPECT_EQ(people["people"][k]["person"], person);
    const json bvh = dealer.Call({{"op", "session.bvh"}, {"session", id}, {"person", person}});
    ASSERT_EQ(bvh["status"], 200) << bvh.dump().substr(0, 300);
    EXPECT_TRUE(bvh["bvh"] == expected.bvh[k]) << "person " << k;
  }
  const json unknown = dealer.Call({{"op", "session.bvh"}, {"session", id}, {"person", 7}});
  EXPECT_EQ(unknown["status"], 404);
  EXPECT_EQ(unknown["error"]["code"], "not_found");
  EXPECT_NE(unknown["error"]["message"].get<std::string>().find("no person 7"), std::string::npos) << unknown.dump();

  json frames = json::array();
  for (const KeypointFrame& f : scene.frames) frames.push_back(FrameJson(f, false));
  const json converted = dealer.Call({{"op", "convert"}, {"width", 1920}, {"height", 1080}, {"people", "all"},
                                      {"temporal", {{"filter", "causal"}}}, {"frames", frames}});
  ASSERT_EQ(converted["status"], 200) << converted.dump().substr(0, 300);
  ASSERT_EQ(converted["people"].size(), 2u);
  for (size_t k = 0; k < 2; ++k) EXPECT_TRUE(converted["people"][k]["bvh"] == expected.bvh[k]) << "person " << k;
}

TEST_F(PeopleTest, BadPeopleValuesAndPersonIdsAreRefusedByName) {
  Http http(server_->http_port());
  for (const json& bad : {json("some"), json(3), json(nullptr), json::array({"all"})}) {
    json open = OpenRequest("all", "causal");
    open["people"] = bad;
    const HttpReply r = http.Post("/v1/sessions", open);
    EXPECT_EQ(r.status, 400) << bad.dump();
    EXPECT_EQ(r.body["error"]["code"], "invalid_request");
    EXPECT_NE(r.body["error"]["message"].get<std::string>().find("\"people\""), std::string::npos) << r.text;
    json convert = {{"width", 1920}, {"height", 1080}, {"people", bad}, {"frames", json::array({json::object({{"people", json::array()}})})}};
    EXPECT_EQ(http.Post("/v1/bvh", convert).body["error"]["code"], "invalid_request") << bad.dump();
  }
  const Scene scene = RenderTestScene(SceneLayout::kApart, 2, false);
  const std::string all = http.Post("/v1/sessions", OpenRequest("all", "causal")).body["session"];
  ASSERT_EQ(http.Post("/v1/sessions/" + all + "/frames", {{"frames", Chunks(scene, false)[1]}}).status, 200);
  for (const char* bad : {"abc", "-1", "99999999999", "1.5", "", "0x1"}) {
    const HttpReply r = http.Get("/v1/sessions/" + all + "/bvh?person=" + bad);
    EXPECT_EQ(r.status, 400) << bad;
    EXPECT_EQ(r.body["error"]["code"], "invalid_request") << bad;
    EXPECT_NE(r.body["error"]["message"].get<std::string>().find("person"), std::string::npos) << r.text;
  }
  const HttpReply twice = http.Get("/v1/sessions/" + all + "/bvh?person=0&person=1");
  EXPECT_EQ(twice.status, 400) << twice.text;
  const HttpReply missing = http.Get("/v1/sessions/" + all + "/bvh?person=12");
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(missing.body["error"]["code"], "not_found");
  EXPECT_NE(missing.body["error"]["message"].get<std::string>().find("no person 12 (its people: 0, 1)"),
            std::string::npos)
      << missing.text;
  const HttpReply which = http.Get("/v1/sessions/" + all + "/bvh");
  EXPECT_EQ(which.status, 400) << "an all session needs the person";
  EXPECT_NE(which.body["error"]["message"].get<std::string>().find("?person=K"), std::string::npos) << which.text;

  const std::string main = http.Post("/v1/sessions", OpenRequest("main", "causal")).body["session"];
  const HttpReply on_main = http.Get("/v1/sessions/" + main + "/bvh?person=0");
  EXPECT_EQ(on_main.status, 400);
  EXPECT_NE(on_main.body["error"]["message"].get<std::string>().find("\"people\": \"all\""), std::string::npos)
      << on_main.text;

  json crowd = json::array();
  for (int k = 0; k <= kMaxPeoplePerFrame; ++k) crowd.push_back(testing::PersonJson(scene.frames[0].people[0]));
  const HttpReply many = http.Post("/v1/sessions/" + all + "/frames", {{"frame", {{"people", crowd}}}});
  EXPECT_EQ(many.status, 400);
  EXPECT_EQ(many.body["error"]["code"], "invalid_keypoints");
  EXPECT_NE(many.body["error"]["message"].get<std::string>().find("at most 16 per frame"), std::string::npos) << many.text;
  json bad_id = {{"people", {{{"body", scene.frames[0].people[0].body}, {"person_id", "x"}}}}};
  const HttpReply id_refused = http.Post("/v1/sessions/" + all + "/frames", {{"frame", bad_id}});
  EXPECT_EQ(id_refused.status, 400);
  EXPECT_NE(id_refused.body["error"]["message"].get<std::string>().find("frame person 0 person_id"), std::string::npos)
      << id_refused.text;
  http.Delete("/v1/sessions/" + all);
  http.Delete("/v1/sessions/" + main);
}

TEST(PeopleLimits, AnAllSessionsPersonFramesAreBoundedByMaxFrames) {
  ServerOptions options = testing::TestOptions();
  options.sessions.max_frames = 40;
  std::unique_ptr<Server> server = testing::StartServer(options);
  ASSERT_TRUE(server);
  Http http(server->http_port());
  const Scene scene = RenderTestScene(SceneLayout::kApart, 2, false);
  const std::string id = http.Post("/v1/sessions", OpenRequest("all", "causal")).body["session"];
  json frames = json::array();
  for (int f = 0; f < 19; ++f) frames.push_back(FrameJson(scene.frames[f], false));
  // 2 x 19 person-frames + 2 tracks = 40: at the limit.
  ASSERT_EQ(http.Post("/v1/sessions/" + id + "/frames", {{"frames", frames}}).status, 200);
  const HttpReply full = http.Post("/v1/sessions/" + id + "/frames", {{"frame", FrameJson(scene.frames[19], false)}});
  EXPECT_EQ(full.status, 413);
  EXPECT_EQ(full.body["error"]["code"], "session_full");
  EXPECT_NE(full.body["error"]["message"].get<std::string>().find("person-frames"), std::string::npos) << full.text;
  EXPECT_EQ(http.Get("/v1/sessions/" + id + "/people").body["frames"], 19) << "a refused append changes nothing";
}

}  // namespace
}  // namespace mocapnet::server
