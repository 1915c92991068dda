// A private tmux server (its own socket) running one command in a detached session of a given
// size, for tests that read a full-screen program's screen (capture-pane) and send it keys.
#pragma once

#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

namespace bdrl::logger::testing {

// Runs `command` through the shell and returns its stdout; `status` gets the exit status.
inline std::string Shell(const std::string& command, int* status = nullptr) {
  std::string output;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return output;
  std::array<char, 4096> buffer{};
  size_t got = 0;
  while ((got = fread(buffer.data(), 1, buffer.size(), pipe)) > 0)
    output.append(buffer.data(), got);
  const int code = pclose(pipe);
  if (status != nullptr) *status = code;
  return output;
}

// The length of the longest line of a captured screen.
inline size_t LongestLine(const std::string& screen) {
  size_t longest = 0, start = 0;
  for (size_t end; (end = screen.find('\n', start)) != std::string::npos; start = end + 1) {
    longest = std::max(longest, end - start);
  }
  return longest;
}

class TmuxSession {
 public:
  TmuxSession(const std::string& command, int width, int height)
      : socket_("bdrl-test-" + std::to_string(getpid())) {
    Shell(Tmux() + " new-session -d -s dash -x " + std::to_string(width) + " -y " +
          std::to_string(height) + " '" + command + "'");
  }
  ~TmuxSession() { Shell(Tmux() + " kill-server 2>/dev/null"); }
  TmuxSession(const TmuxSession&) = delete;
  TmuxSession& operator=(const TmuxSession&) = delete;

  std::string Capture() { return Shell(Tmux() + " capture-pane -p -t dash 2>/dev/null"); }
  void SendKeys(const std::string& keys) { Shell(Tmux() + " send-keys -t dash " + keys); }
  void Resize(int width, int height) {
    Shell(Tmux() + " resize-window -t dash -x " + std::to_string(width) + " -y " +
          std::to_string(height));
  }
  bool Alive() {
    int status = 0;
    Shell(Tmux() + " has-session -t dash 2>/dev/null", &status);
    return status == 0;
  }
  // Captures until `done(screen)` holds or `timeout_s` passes; returns the last screen.
  template <typename Predicate>
  std::string WaitForScreen(Predicate done, double timeout_s) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    std::string screen = Capture();
    while (!done(screen) && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));  // capture poll interval
      screen = Capture();
    }
    return screen;
  }
  // Waits for a screen that shows every one of `texts` (a capture may catch a half-done redraw).
  std::string WaitForTexts(const std::vector<std::string>& texts, double timeout_s) {
    return WaitForScreen(
        [&texts](const std::string& screen) {
          for (const auto& text : texts) {
            if (screen.find(text) == std::string::npos) return false;
          }
          return true;
        },
        timeout_s);
  }
  bool WaitForExit(double timeout_s) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (Alive()) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));  // exit poll interval
    }
    return true;
  }

 private:
  std::string Tmux() const { return "tmux -L " + socket_ + " -f /dev/null"; }
  std::string socket_;
};

}  // namespace bdrl::logger::testing
