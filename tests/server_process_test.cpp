// The mocapnet-server binary as an operator runs it: options and
// environment variables, start-up errors, and a graceful stop on SIGTERM
// while requests are in flight. Real process, real loopback sockets, every
// wait bounded.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include <httplib.h>

#include "run_command.h"
#include "server_process.h"

namespace {

using nlohmann::json;

using mocapnet::test_support::CommandResult;

CommandResult Command(const std::string& command) { return mocapnet::test_support::RunCommand(command); }

using mocapnet::test_support::ServerProcess;

const std::string kServer = MOCAPNET_SERVER_BIN;
const std::string kModels = MOCAPNET_SOURCE_DIR "/models";

TEST(ServerProcess, HelpListsEveryOptionWithItsDefaultAndVariable) {
  const CommandResult help = Command(kServer + " --help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* text : {"--models", "--http", "(default: 127.0.0.1:8080)", "[$MOCAPNET_HTTP]", "--zmq",
                           "(default: tcp://127.0.0.1:5555)", "--threads", "--max-batch", "--max-wait-us", "--batch",
                           "--max-sessions", "--session-idle", "[$MOCAPNET_SESSION_IDLE]", "--max-body", "--max-unread-zmq-bytes",
                           "--log-json", "SIGTERM", "--session-store", "(default: memory)",
                           "[$MOCAPNET_SESSION_STORE]", "(default: info) [$MOCAPNET_LOG_LEVEL]",
                           "(default: on) [$MOCAPNET_BATCH]", "(default: 0) [$MOCAPNET_DRAIN_SECONDS]",
                           "--weights", "[$MOCAPNET_WEIGHTS]"}) {
    EXPECT_NE(help.output.find(text), std::string::npos) << text;
  }
  // The compute threads' default is the server library's: one per core it may run on (its affinity, inherited).
  cpu_set_t cpus;
  ASSERT_EQ(sched_getaffinity(0, sizeof cpus, &cpus), 0);
  const std::string cores = std::to_string(std::max(1, CPU_COUNT(&cpus)));
  EXPECT_NE(help.output.find("(default: " + cores + ") [$MOCAPNET_COMPUTE_THREADS]"), std::string::npos) << help.output;
}

TEST(ServerProcess, AServerPinnedToOneCoreDefaultsToOneComputeThread) {
  const CommandResult help = Command("taskset -c 0 " + kServer + " --help");
  EXPECT_EQ(help.exit_code, 0) << help.output;
  EXPECT_NE(help.output.find("(default: 1) [$MOCAPNET_COMPUTE_THREADS]"), std::string::npos) << help.output;
}

TEST(ServerProcess, BadOptionsAndVariablesAreRefusedWithTheirName) {
  CommandResult r = Command(kServer + " --threads many");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--threads: expected a whole number, got 'many'"), std::string::npos) << r.output;
  r = Command("MOCAPNET_MAX_BATCH=0 " + kServer);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--max-batch (from $MOCAPNET_MAX_BATCH): 0 is outside [1, 4096]"), std::string::npos)
      << r.output;
  r = Command(kServer + " --batch maybe");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--batch: expected on or off, got 'maybe'"), std::string::npos) << r.output;
  r = Command("MOCAPNET_VIEWER=sometimes " + kServer);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--viewer (from $MOCAPNET_VIEWER): expected on, off or auto, got 'sometimes'"),
            std::string::npos) << r.output;
  r = Command("MOCAPNET_LOG_LEVEL=loud " + kServer);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--log-level (from $MOCAPNET_LOG_LEVEL): unknown log level 'loud'"), std::string::npos)
      << r.output;
  r = Command(kServer + " --rate-limit -1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--rate-limit: -1 is outside [0, 1e+06]"), std::string::npos) << r.output;
  r = Command(kServer + " --max-body 4096 --max-request-bytes 2048");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--max-request-bytes (2048) must be at least --max-body (4096)"), std::string::npos) << r.output;
  r = Command(kServer + " --weights fp16");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--weights: expected fp32, bf16 or int8, got 'fp16'"), std::string::npos) << r.output;
  r = Command("MOCAPNET_WEIGHTS=int4 " + kServer);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--weights (from $MOCAPNET_WEIGHTS): expected fp32, bf16 or int8, got 'int4'"),
            std::string::npos) << r.output;
  r = Command("MOCAPNET_SESSION_STORE=redis://cache " + kServer);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--session-store (from $MOCAPNET_SESSION_STORE): 'redis://cache' has no HOST:PORT"),
            std::string::npos) << r.output;
  r = Command(kServer + " --models /nonexistent/models --http 127.0.0.1:0 --zmq off");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("models folder /nonexistent/models: no such directory"), std::string::npos) << r.output;
  r = Command(kServer + " --models " + kModels + " --http 127.0.0.1:99999 --zmq off");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("port must be 0..65535"), std::string::npos) << r.output;
}

TEST(ServerProcess, SigtermFinishesRequestsInFlightAndExitsZero) {
  // Requests wait up to 300 ms in the batcher, so several are in flight when the signal comes.
  ServerProcess server({"--models", kModels, "--http", "127.0.0.1:0", "--zmq", "tcp://127.0.0.1:0", "--log-json",
                        "--max-wait-us", "300000", "--max-batch", "1000"});
  const json listening = server.WaitForEvent("listening");
  const std::string http = listening.value("http", "");
  ASSERT_FALSE(http.empty());
  const int port = std::stoi(http.substr(http.rfind(':') + 1));
  const std::string body =
      R"({"width": 640, "height": 480, "frame": {"body": [)" + [] {
        std::string values;
        for (int p = 0; p < 25; ++p) values += (p ? ", " : "") + std::to_string(300 + 3 * p) + ", " + std::to_string(100 + 12 * p) + ", 0.9";
        return values;
      }() + "]}}";
  std::vector<int> statuses(4, 0);
  std::vector<std::thread> clients;
  for (size_t i = 0; i < statuses.size(); ++i) {
    clients.emplace_back([&, i] {
      httplib::Client c("127.0.0.1", port);
      c.set_read_timeout(20);
      const auto r = c.Post("/v1/estimate", body, "application/json");
      statuses[i] = r ? r->status : -1;
    });
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(120));
  EXPECT_EQ(server.StopWith(SIGTERM), 0);
  for (std::thread& t : clients) t.join();
  for (int s : statuses) EXPECT_EQ(s, 200);
}

}  // namespace
