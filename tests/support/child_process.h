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

#include "support/read_file.h"

namespace bdrl::testing {

// Where a child's output goes and what it finds in its environment.
struct ChildOptions {
  std::string stderr_path;       // a file for the child's standard error (empty: the test's)
  std::string stdout_path;       // a file for its standard output (empty: the test's); the same
                                 // path as stderr_path puts both streams in one file
  std::vector<std::string> env;  // "KEY=value" entries over the test's environment
};

class ChildProcess {
 public:
  // stderr_path: a file that receives the child's standard error (empty: the test's).
  explicit ChildProcess(const std::vector<std::string>& argv, const std::string& stderr_path = "")
      : ChildProcess(argv, ChildOptions{stderr_path, "", {}}) {}

  ChildProcess(const std::vector<std::string>& argv, const ChildOptions& options) {
    std::vector<char*> args;
    for (const auto& arg : argv) args.push_back(const_cast<char*>(arg.c_str()));
    args.push_back(nullptr);
    // The environment is built before fork: the child of a threaded test may only call
    // async-signal-safe functions, so it cannot edit its environment itself.
    std::vector<std::string> env_strings = options.env;
    for (char** e = environ; *e != nullptr; ++e) {
      const std::string entry(*e);
      const std::string key = entry.substr(0, entry.find('='));
      bool overridden = false;
      for (const auto& o : options.env) overridden |= o.compare(0, key.size() + 1, key + "=") == 0;
      if (!overridden) env_strings.push_back(entry);
    }
    std::vector<char*> envp;
    for (auto& entry : env_strings) envp.push_back(entry.data());
    envp.push_back(nullptr);
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      const auto redirect = [](const std::string& path, int target) {
        const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd < 0) std::_Exit(126);
        dup2(fd, target);
        close(fd);
      };
      if (!options.stderr_path.empty()) redirect(options.stderr_path, STDERR_FILENO);
      if (!options.stdout_path.empty()) {
        if (options.stdout_path == options.stderr_path) {
          dup2(STDERR_FILENO, STDOUT_FILENO);
        } else {
          redirect(options.stdout_path, STDOUT_FILENO);
        }
      }
      execve(args[0], args.data(), envp.data());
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
  // Polls `path`, a file this child writes, until it holds `text`: true then; false when the
  // child exits first or `timeout_s` passes.
  bool WaitForText(const std::string& path, const std::string& text, double timeout_s) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (ReadFile(path).find(text) == std::string::npos) {
      if (!running() || std::chrono::steady_clock::now() > deadline) {
        return ReadFile(path).find(text) != std::string::npos;
      }
      usleep(1000);  // poll interval of the file check, not a wait for an event
    }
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
