// GET /viewer against a real server: the built files with their types, the
// API's access control, and a clear JSON error when the viewer is off or was
// not built (the server builds and serves without node_modules).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "raw_client.h"
#include "test_clients.h"
#include "viewer_files.h"

namespace mocapnet::server {
namespace {

namespace fs = std::filesystem;
using testing::Http;

// A viewer build of two files in a fresh folder.
std::string MakeViewerDir() {
  const fs::path dir = fs::temp_directory_path() / ("mocapnet-viewer-test-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "index.html") << "<!doctype html><title>mocapnet viewer</title>";
  std::ofstream(dir / "app.js") << "console.log('app');";
  return dir.string();
}

std::unique_ptr<Server> StartWith(const std::string& viewer, const std::string& dir, const std::string& keys = "") {
  ServerOptions options = testing::TestOptions();
  options.viewer = viewer;
  options.viewer_dir = dir;
  options.access.keys = keys;
  return testing::StartServer(options);
}

TEST(Viewer, ServesTheBuiltFilesWithTheirTypesOnLoopbackByDefault) {
  const std::string dir = MakeViewerDir();
  std::unique_ptr<Server> server = StartWith("auto", dir);
  ASSERT_TRUE(server);
  Http http(server->http_port());
  for (const char* path : {"/viewer", "/viewer/"}) {
    const testing::HttpReply page = http.Get(path);
    EXPECT_EQ(page.status, 200) << path;
    EXPECT_EQ(page.header("Content-Type"), "text/html; charset=utf-8");
    EXPECT_NE(page.text.find("mocapnet viewer"), std::string::npos);
    EXPECT_NE(page.header("Content-Security-Policy").find("default-src 'self'"), std::string::npos);
  }
  const testing::HttpReply script = http.Get("/viewer/app.js");
  EXPECT_EQ(script.status, 200);
  EXPECT_EQ(script.header("Content-Type"), "text/javascript; charset=utf-8");
  // Only files of the build exist: no path reaches the file system.
  for (const char* path : {"/viewer/missing.js", "/viewer/../CMakeLists.txt", "/viewer/%2e%2e/CMakeLists.txt"}) {
    const testing::HttpReply missing = http.Get(path);
    EXPECT_EQ(missing.status, 404) << path;
    EXPECT_EQ(testing::ErrorCode(missing.body), "not_found") << path;
  }
  fs::remove_all(dir);
}

TEST(Viewer, NotBuiltIsAClearJsonError) {
  std::unique_ptr<Server> server = StartWith("on", "/nonexistent/viewer");
  ASSERT_TRUE(server);
  const testing::HttpReply reply = Http(server->http_port()).Get("/viewer");
  EXPECT_EQ(reply.status, 503);
  EXPECT_EQ(testing::ErrorCode(reply.body), "viewer_not_built");
  const std::string message = reply.body["error"]["message"];
  EXPECT_NE(message.find("/nonexistent/viewer/index.html"), std::string::npos) << message;
  EXPECT_NE(message.find("npm ci"), std::string::npos) << message;
}

TEST(Viewer, OffIsNotFoundSayingSo) {
  const std::string dir = MakeViewerDir();
  std::unique_ptr<Server> server = StartWith("off", dir);
  ASSERT_TRUE(server);
  const testing::HttpReply reply = Http(server->http_port()).Get("/viewer");
  EXPECT_EQ(reply.status, 404);
  EXPECT_NE(reply.body["error"]["message"].get<std::string>().find("--viewer off"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Viewer, NeedsTheApiKeyAsEveryRoute) {
  const std::string dir = MakeViewerDir();
  const std::string key = "viewer-test-key-0123456789";
  std::unique_ptr<Server> server = StartWith("on", dir, key);
  ASSERT_TRUE(server);
  testing::Raw without(server->http_port());
  without.Send("GET /viewer HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_EQ(without.Read().status, 401);
  testing::Raw with(server->http_port());
  with.Send("GET /viewer HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + key + "\r\n\r\n");
  EXPECT_EQ(with.Read().status, 200);
  fs::remove_all(dir);
}

TEST(Viewer, AutoMeansLoopbackOnly) {
  EXPECT_TRUE(IsLoopbackAddress("127.0.0.1:8080"));
  EXPECT_TRUE(IsLoopbackAddress("127.3.0.1:0"));
  EXPECT_TRUE(IsLoopbackAddress("localhost:8080"));
  EXPECT_TRUE(IsLoopbackAddress("[::1]:8080"));
  EXPECT_FALSE(IsLoopbackAddress("0.0.0.0:8080"));
  EXPECT_FALSE(IsLoopbackAddress("10.0.0.5:8080"));
  EXPECT_FALSE(IsLoopbackAddress("[::]:8080"));
}

}  // namespace
}  // namespace mocapnet::server
