// The documented protocols (proto/) against the real server: replies of a
// running server, and the requests the tests send, match the JSON Schemas;
// openapi.yaml, zmq.md and the ZeroMQ request schema document exactly the
// rows of proto::kOperations, and the fronts serve every row.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "mocapnet/proto/operations.h"
#include "request.h"
#include "schema_check.h"
#include "test_clients.h"

namespace mocapnet::server {
namespace {

using nlohmann::json;
using testing::Dealer;
using testing::Http;

const std::string kProto = MOCAPNET_SOURCE_DIR "/proto";

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class ProtoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = testing::StartServer(testing::TestOptions());
    ASSERT_TRUE(server_);
  }
  void ExpectMatches(const json& value, const std::string& schema) {
    EXPECT_EQ(schemas_.Check(value, schema), "") << schema << " vs " << value.dump().substr(0, 300);
  }
  std::unique_ptr<Server> server_;
  testing::SchemaChecker schemas_{kProto + "/schemas"};
  testing::WalkFrames walk_ = testing::MakeWalkFrames(4);
};

TEST_F(ProtoTest, HttpRepliesMatchTheirSchemas) {
  Http http(server_->http_port());
  ExpectMatches(http.Get("/v1/models").body, "models-reply.schema.json");
  ExpectMatches(http.Get("/v1/skeleton").body, "skeleton-reply.schema.json");

  json frames = testing::FramesJson(walk_, 0, 3);
  frames.push_back(json::object({{"people", json::array()}}));
  const json estimate = {{"width", 1920}, {"height", 1080}, {"lambda", 2.0}, {"frames", frames}};
  ExpectMatches(estimate, "estimate-request.schema.json");
  ExpectMatches(http.Post("/v1/estimate", estimate).body, "estimate-reply.schema.json");
  json refined = estimate;
  refined["refine"] = {{"enabled", true}, {"iterations", 3}, {"loss", "cauchy"}};
  ExpectMatches(refined, "estimate-request.schema.json");
  ExpectMatches(http.Post("/v1/estimate", refined).body, "estimate-reply.schema.json");
  refined["proportions"] = {1, 1, 1, 0.9, 0.9, 1, 1.1, 1.05};
  ExpectMatches(refined, "estimate-request.schema.json");
  ExpectMatches(http.Post("/v1/estimate", refined).body, "estimate-reply.schema.json");
  for (const json& outside : {json("tall"), json::array({1, 1}), json::array({2, 1, 1, 1, 1, 1, 1, 1})}) {
    refined["proportions"] = outside;  // what the server refuses, the schema does too
    EXPECT_NE(schemas_.Check(refined, "estimate-request.schema.json"), "") << outside.dump();
  }
  refined.erase("proportions");

  // The example request of a MediaPipe user: normalized landmarks and a 70 degree lens.
  const json mediapipe = json::parse(ReadText(kProto + "/examples/mediapipe-request.json"));
  ExpectMatches(mediapipe, "estimate-request.schema.json");
  const testing::HttpReply estimated = http.Post("/v1/estimate", mediapipe);
  EXPECT_EQ(estimated.status, 200) << estimated.body.dump().substr(0, 300);
  ExpectMatches(estimated.body, "estimate-reply.schema.json");

  const json open = {{"width", 1920}, {"height", 1080}, {"fps", 30}, {"camera", {{"fov", 75}}}, {"refine", "on"},
                     {"proportions", "auto"}, {"floor", true}};
  ExpectMatches(open, "session-open-request.schema.json");
  const json opened = http.Post("/v1/sessions", open).body;
  ExpectMatches(opened, "session-opened.schema.json");
  const std::string id = opened["session"];
  EXPECT_NEAR(opened["camera"]["fov"].get<double>(), 75.0, 1e-9);
  const json append = {{"first_frame", 0}, {"coordinates", "pixels"}, {"frames", frames}};
  ExpectMatches(append, "append-request.schema.json");
  ExpectMatches(http.Post("/v1/sessions/" + id + "/frames", append).body, "append-reply.schema.json");
  ExpectMatches(http.Get("/v1/sessions").body, "sessions-list-reply.schema.json");
  ExpectMatches(http.Delete("/v1/sessions/" + id).body, "session-closed.schema.json");

  // Several people: an "all" session, its people, and the one-shot conversion of every person.
  json two = json::array();
  for (int f = 0; f < 6; ++f) {
    json person = testing::PersonJson(walk_.people[f % 4]);
    person["person_id"] = 3;
    two.push_back({{"people", {person, {{"pose_keypoints_2d", walk_.people[(f + 1) % 4].body}, {"person_id", {9}}}}}});
  }
  const json open_all = {{"width", 1920}, {"height", 1080}, {"people", "all"}};
  ExpectMatches(open_all, "session-open-request.schema.json");
  const json opened_all = http.Post("/v1/sessions", open_all).body;
  ExpectMatches(opened_all, "session-opened.schema.json");
  const std::string all = opened_all["session"];
  const json append_all = {{"frames", two}};
  ExpectMatches(append_all, "append-request.schema.json");
  const json appended = http.Post("/v1/sessions/" + all + "/frames", append_all).body;
  ExpectMatches(appended, "append-reply.schema.json");
  EXPECT_EQ(appended["frames"][5]["people"].size(), 2u) << appended.dump().substr(0, 300);
  const json people = http.Get("/v1/sessions/" + all + "/people").body;
  ExpectMatches(people, "people-reply.schema.json");
  EXPECT_EQ(people["people"].size(), 2u) << people.dump();
  EXPECT_EQ(http.Get("/v1/sessions/" + all + "/bvh?person=0").status, 200);
  const json convert_all = {{"width", 1920}, {"height", 1080}, {"people", "all"}, {"frames", two}};
  ExpectMatches(convert_all, "estimate-request.schema.json");
  ExpectMatches(http.Post("/v1/bvh", convert_all).body, "bvh-people-reply.schema.json");

  for (const json& error : {http.Get("/v1/sessions/" + all + "/bvh?person=x").body,
                            http.Get("/v1/sessions/" + all + "/bvh?person=5").body,
                            http.PostText("/v1/estimate", "{").body, http.Post("/v1/estimate", {{"width", 1}}).body,
                            http.Get("/v1/sessions/" + id + "/bvh").body, http.Get("/nowhere").body}) {
    ExpectMatches(error, "error.schema.json");
  }
}

TEST_F(ProtoTest, TheHttpFrontServesEveryRowWithAnHttpRoute) {
  Http http(server_->http_port());
  for (const proto::Operation& op : proto::kOperations) {
    if (!op.method || std::string(op.name) == "session.events") continue;  // an event stream stays open
    std::string path = proto::SessionPath(op, "0");
    if (const size_t at = path.find("{file}"); at != std::string::npos) path.replace(at, 6, "index.html");
    const std::string method = op.method;
    const testing::HttpReply reply = method == "GET"    ? http.Get(path)
                                     : method == "POST" ? http.Post(path, json::object())
                                                        : http.Delete(path);
    EXPECT_NE(reply.status, 0) << method << " " << path;
    EXPECT_EQ(reply.body.dump().find("no route"), std::string::npos) << method << " " << path << ": " << reply.body.dump();
  }
  EXPECT_NE(http.Get("/v1/nowhere").body.dump().find("no route"), std::string::npos);  // what the check looks for
}

TEST_F(ProtoTest, ZeroMqRepliesMatchTheirSchemas) {
  Dealer dealer(server_->zmq_endpoint());
  for (const proto::Operation& row : proto::kOperations) {  // every op of the table is served
    if (!row.zmq) continue;
    const json op = row.name;
    json request = {{"op", op}, {"id", op}, {"session", "0"}};
    ExpectMatches(request, "zmq-request.schema.json");
    const json reply = dealer.Call(request);
    ExpectMatches(reply, "zmq-reply.schema.json");
    EXPECT_EQ(reply["id"], op);
    EXPECT_EQ(reply.dump().find("unknown op"), std::string::npos) << op;
  }
  EXPECT_NE(dealer.Call({{"op", "nope"}}).dump().find("unknown op"), std::string::npos);  // what the check looks for
  json estimate = {{"op", "estimate"}, {"id", 7}, {"width", 1920}, {"height", 1080}, {"frames", testing::FramesJson(walk_, 0, 2)}};
  const json reply = dealer.Call(estimate);
  ExpectMatches(reply, "zmq-reply.schema.json");
  ExpectMatches(reply, "estimate-reply.schema.json");
  const json opened = dealer.Call({{"op", "session.open"}, {"width", 640}, {"height", 480}});
  ExpectMatches(opened, "session-opened.schema.json");
  const json bvh = dealer.Call({{"op", "session.bvh"}, {"session", opened["session"]}});
  ExpectMatches(bvh, "zmq-reply.schema.json");
  ExpectMatches(dealer.Call({{"op", "session.people"}, {"session", opened["session"]}}), "people-reply.schema.json");
  const json person = {{"op", "session.bvh"}, {"session", opened["session"]}, {"person", 0}};
  ExpectMatches(person, "zmq-request.schema.json");
  ExpectMatches(dealer.Call(person), "error.schema.json");  // a "main" session has no per-person files
  ExpectMatches(dealer.Call({{"op", "nope"}}), "error.schema.json");
}

TEST(ProtoDocuments, TheCheckerRefusesWhatTheSchemasExclude) {
  testing::SchemaChecker schemas(kProto + "/schemas");
  const json row(std::vector<double>(131, 0.0));
  const json reply = {{"lambda", 1.0},
                      {"frames", {{{"result", "ok"}, {"row", row}}}},
                      {"refine", RefineJson(RefineOptions{})},
                      {"timing", {{"parse_ms", 0}, {"estimate_ms", 0}, {"total_ms", 0}}}};
  EXPECT_NE(schemas.Check(reply, "estimate-reply.schema.json").find("/frames/0/row: matches none of anyOf"),
            std::string::npos);
  EXPECT_NE(schemas.Check({{"error", {{"code", "oops"}, {"message", "m"}}}}, "error.schema.json").find("not one of"),
            std::string::npos);
  EXPECT_NE(schemas.Check({{"session", "XYZ"}}, "session-opened.schema.json").find("missing"), std::string::npos);
}

// The (method, path) pairs openapi.yaml documents: "  /path:" lines, each
// followed by its "    get:" (post, delete, ...) lines.
std::set<std::pair<std::string, std::string>> DocumentedRoutes(const std::string& openapi) {
  std::set<std::pair<std::string, std::string>> routes;
  const std::regex path_line(R"re(^  (/[^:]*):\s*$)re"), method_line(R"re(^    (get|post|put|patch|delete):\s*$)re");
  std::istringstream lines(openapi);
  std::string path;
  bool in_paths = false;
  for (std::string line; std::getline(lines, line);) {
    if (!line.empty() && line[0] != ' ') in_paths = line == "paths:";
    std::smatch m;
    if (!in_paths) continue;
    if (std::regex_match(line, m, path_line)) path = m[1];
    if (std::regex_match(line, m, method_line) && !path.empty()) {
      std::string method = m[1];
      for (char& c : method) c = static_cast<char>(std::toupper(c));
      routes.insert({method, path});
    }
  }
  return routes;
}

// The ops of zmq.md's operations table: its "| `op` | ..." rows.
std::set<std::string> DocumentedZmqOps(const std::string& zmq_doc) {
  std::set<std::string> ops;
  const std::regex row(R"re(^\| `([^`]+)` \|)re");
  std::istringstream lines(zmq_doc);
  for (std::string line; std::getline(lines, line);) {
    if (std::smatch m; std::regex_search(line, m, row)) ops.insert(m[1]);
  }
  return ops;
}

TEST(ProtoDocuments, OpenApiDocumentsExactlyTheOperationTablesRoutes) {
  const std::set<std::pair<std::string, std::string>> documented =
      DocumentedRoutes(ReadText(kProto + "/openapi.yaml"));
  std::set<std::pair<std::string, std::string>> table;
  for (const proto::Operation& op : proto::kOperations) {
    if (op.method) table.insert({op.method, op.path});
  }
  for (const auto& [method, path] : table) {
    EXPECT_TRUE(documented.count({method, path})) << method << " " << path << " is not documented in openapi.yaml";
  }
  for (const auto& [method, path] : documented) {
    EXPECT_TRUE(table.count({method, path})) << method << " " << path << " in openapi.yaml has no row in proto::kOperations";
  }
  EXPECT_GE(documented.size(), 16u);
}

TEST(ProtoDocuments, ZmqMdAndTheRequestSchemaNameExactlyTheOperationTablesOps) {
  std::set<std::string> table;
  for (const proto::Operation& op : proto::kOperations) {
    if (op.zmq) table.insert(op.name);
  }
  const std::set<std::string> documented = DocumentedZmqOps(ReadText(kProto + "/zmq.md"));
  std::set<std::string> schema;
  const json request_schema = json::parse(ReadText(kProto + "/schemas/zmq-request.schema.json"));
  for (const json& op : request_schema["properties"]["op"]["enum"]) schema.insert(op.get<std::string>());
  EXPECT_EQ(documented, table) << "zmq.md's operations table vs the rows with zmq set";
  EXPECT_EQ(schema, table) << "zmq-request.schema.json's op enum vs the rows with zmq set";
  EXPECT_GE(table.size(), 12u);
}

TEST(ProtoDocuments, TheDocumentReadersSeeWhatARowLacks) {
  // What the two checks above compare: a route or op the table lacks shows as one more entry.
  const std::string openapi = "paths:\n  /v1/x:\n    get:\n      summary: x\n    delete:\n  /v1/y/{id}:\n    post:\n"
                              "components:\n  /not/a/path:\n    get:\n";
  const std::set<std::pair<std::string, std::string>> routes = {{"GET", "/v1/x"}, {"DELETE", "/v1/x"}, {"POST", "/v1/y/{id}"}};
  EXPECT_EQ(DocumentedRoutes(openapi), routes);
  EXPECT_EQ(DocumentedZmqOps("| op | HTTP |\n|---|---|\n| `health` | GET /healthz |\n| `a.b` | x |\ntext `c` |\n"),
            (std::set<std::string>{"health", "a.b"}));
}

TEST(ProtoDocuments, OpenApiSchemasExist) {
  const std::string openapi = ReadText(kProto + "/openapi.yaml");
  const std::regex ref(R"re(\$ref: "(schemas/[^"]+)")re");
  for (std::sregex_iterator it(openapi.begin(), openapi.end(), ref), end; it != end; ++it) {
    const std::string file = kProto + "/" + std::string((*it)[1]);
    EXPECT_TRUE(std::filesystem::exists(file)) << file;
    EXPECT_FALSE(json::parse(ReadText(file), nullptr, false).is_discarded()) << file << " is not JSON";
  }
}

}  // namespace
}  // namespace mocapnet::server
