// A mocapnet-server process for the end-to-end tests: started with
// arguments, its log (stderr, --log-json) read line by line, stopped with a
// signal; every wait bounded. The destructor kills it if it still runs.
//
// Thread safety: one controlling thread, but for ReadLogInBackground().
#pragma once

#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

namespace mocapnet::test_support {

class ServerProcess {
 public:
  explicit ServerProcess(const std::vector<std::string>& args, const std::string& binary = MOCAPNET_SERVER_BIN) {
    int fds[2];
    EXPECT_EQ(pipe(fds), 0);
    // argv is built before fork: the child of a threaded process may only
    // make async-signal-safe calls until exec (no malloc).
    std::vector<char*> argv = {const_cast<char*>(binary.c_str())};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    pid_ = fork();
    if (pid_ == 0) {
      dup2(fds[1], STDERR_FILENO);
      close(fds[0]);
      execv(binary.c_str(), argv.data());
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
    if (drain_.joinable()) drain_.join();  // ends at the log's end of file
    close(log_fd_);
  }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  pid_t pid() const { return pid_; }

  // The next log line holding `event`, waiting at most `seconds`.
  nlohmann::json WaitForEvent(const std::string& event, int seconds = 30) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
    while (std::chrono::steady_clock::now() < deadline) {
      for (size_t nl; (nl = buffer_.find('\n')) != std::string::npos;) {
        const std::string line = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        log_ += line + "\n";
        const nlohmann::json record = nlohmann::json::parse(line, nullptr, false);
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
    return nlohmann::json();
  }
  // The HTTP port of a "listening" log line (0 if it has none).
  static int HttpPort(const nlohmann::json& listening) {
    const std::string http = listening.is_object() ? listening.value("http", "") : "";
    return http.empty() ? 0 : std::stoi(http.substr(http.rfind(':') + 1));
  }

  // From now on the log is read on a thread of its own, so that a busy
  // server never blocks on a full pipe; WaitForEvent may not be called after.
  void ReadLogInBackground() {
    drain_ = std::thread([this] {
      char chunk[4096];
      for (ssize_t n; (n = read(log_fd_, chunk, sizeof chunk)) > 0;) {
        std::lock_guard<std::mutex> lock(drained_mutex_);
        drained_.append(chunk, n);
      }
    });
  }
  // What the background reader has read so far.
  std::string DrainedLog() {
    std::lock_guard<std::mutex> lock(drained_mutex_);
    return drained_;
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
  std::thread drain_;
  std::mutex drained_mutex_;
  std::string drained_;
};

}  // namespace mocapnet::test_support
