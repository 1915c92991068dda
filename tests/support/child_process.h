// A child process for multi-process tests: started with fork/exec, stopped with SIGTERM (then
// SIGKILL) when the object goes away, so a failing test never leaves services behind.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace bdrl::testing {

class ChildProcess {
 public:
  // stderr_path: a file that receives the child's standard error (empty: the test's).
  explicit ChildProcess(const std::vector<std::string>& argv, const std::string& stderr_path = "") {
    std::vector<char*> args;
    for (const auto& arg : argv) args.push_back(const_cast<char*>(arg.c_str()));
    args.push_back(nullptr);
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      if (!stderr_path.empty()) {
        const int fd = open(stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd < 0) std::_Exit(126);
        dup2(fd, STDERR_FILENO);
        close(fd);
      }
      execv(args[0], args.data());
      std::_Exit(127);
    }
  }
  ~ChildProcess() { Stop(); }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  bool running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      exit_status_ = status;
      pid_ = -1;
      return false;
    }
    return true;
  }
  // Waits up to `timeout_s` for the child to exit by itself; true with its status in `status`.
  bool WaitExit(double timeout_s, int* status) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (running()) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      usleep(10000);  // poll interval of the exit check, not a wait for an event
    }
    *status = exit_status_;
    return true;
  }
  // Sends `signal` and waits up to `timeout_s` for the exit; then SIGKILL. Returns the status.
  int Stop(int signal = SIGTERM, double timeout_s = 5.0) {
    if (pid_ <= 0) return exit_status_;
    kill(pid_, signal);
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      if (!running()) return exit_status_;
      std::this_thread::yield();
      usleep(1000);  // poll interval of the exit check, not a wait for an event
    }
    kill(pid_, SIGKILL);
    waitpid(pid_, &exit_status_, 0);
    pid_ = -1;
    return exit_status_;
  }

 private:
  pid_t pid_ = -1;
  int exit_status_ = 0;
};

// GTEST_SKIP with the reason when tests/netns_run.sh could not make a namespace.
#define BDRL_SKIP_WITHOUT_NETNS()                                     \
  do {                                                                \
    if (const char* reason = std::getenv("BDRL_NETNS_UNAVAILABLE")) { \
      GTEST_SKIP() << "no network namespace: " << reason;             \
    }                                                                 \
  } while (0)

}  // namespace bdrl::testing
