// The mocapnet-server binary as an operator runs it: options and
// environment variables, start-up errors, and a graceful stop on SIGTERM
// while requests are in flight. Real process, real loopback sockets, every
// wait bounded.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include <httplib.h>

#include "run_command.h"

namespace {

using nlohmann::json;

using mocapnet::test_support::CommandResult;

CommandResult Command(const std::string& command) { return mocapnet::test_support::RunCommand(command); }

const std::string kServer = MOCAPNET_SERVER_BIN;
const std::string kModels = MOCAPNET_SOURCE_DIR "/models";

// A server process whose stderr (the log) is read line by line.
class ServerProcess {
 public:
  explicit ServerProcess(const std::vector<std::string>& args) {
    int fds[2];
    EXPECT_EQ(pipe(fds), 0);
    pid_ = fork();
    if (pid_ == 0) {
      dup2(fds[1], STDERR_FILENO);
      close(fds[0]);
      std::vector<char*> argv = {const_cast<char*>(kServer.c_str())};
      for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(kServer.c_str(), argv.data());
      _exit(127);
    }
    close(fds[1]);
    log_fd_ = fds[0];
  }
  ~ServerProcess() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    close(log_fd_);
  }

  // The next log line holding `event`, waiting at most `seconds`.
  json WaitForEvent(const std::string& event, int seconds = 30) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
    while (std::chrono::steady_clock::now() < deadline) {
      for (size_t nl; (nl = buffer_.find('\n')) != std::string::npos;) {
        const std::string line = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        log_ += line + "\n";
        const json record = json::parse(line, nullptr, false);
        if (!record.is_discarded() && record.value("event", "") == event) return record;
      }
      pollfd p{log_fd_, POLLIN, 0};
      if (poll(&p, 1, 100) > 0) {
        char chunk[4096];
        const ssize_t n = read(log_fd_, chunk, sizeof chunk);
        if (n <= 0) break;
        buffer_.append(chunk, n);
      }
    }
    ADD_FAILURE() << "no '" << event << "' log line; log so far:\n" << log_ << buffer_;
    return json();
  }

  // Exit code after a signal, or -1 if it did not exit within `seconds`.
  int StopWith(int signal, int seconds = 30) {
    kill(pid_, signal);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
    int status = 0;
    while (std::chrono::steady_clock::now() < deadline) {
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        exited_ = true;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }

 private:
  pid_t pid_ = -1;
  int log_fd_ = -1;
  bool exited_ = false;
  std::string buffer_, log_;
};

TEST(ServerProcess, HelpListsEveryOptionWithItsDefaultAndVariable) {
  const CommandResult help = Command(kServer + " --help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* text : {"--models", "--http", "(default: 127.0.0.1:8080)", "[$MOCAPNET_HTTP]", "--zmq",
                           "(default: tcp://127.0.0.1:5555)", "--threads", "--max-batch", "--max-wait-us", "--batch",
                           "--max-sessions", "--session-idle", "[$MOCAPNET_SESSION_IDLE]", "--max-body",
                           "--log-json", "SIGTERM"}) {
    EXPECT_NE(help.output.find(text), std::string::npos) << text;
  }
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
