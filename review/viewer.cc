#include "review/viewer.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace bdrl::review {

namespace fs = std::filesystem;

namespace {

bool OnPath(const std::string& program, const std::string& path) {
  size_t start = 0;
  while (start <= path.size()) {
    size_t end = path.find(':', start);
    if (end == std::string::npos) end = path.size();
    const std::string dir = path.substr(start, end - start);
    if (!dir.empty()) {
      const fs::path candidate = fs::path(dir) / program;
      std::error_code ec;
      if (fs::is_regular_file(candidate, ec) && ::access(candidate.c_str(), X_OK) == 0) {
        return true;
      }
    }
    start = end + 1;
  }
  return false;
}

}  // namespace

ViewerEnvironment ViewerEnvironment::FromProcess() {
  const auto get = [](const char* name) {
    const char* v = std::getenv(name);
    return std::string(v != nullptr ? v : "");
  };
  return {get("DISPLAY"), get("WAYLAND_DISPLAY"), get("PATH")};
}

std::vector<std::string> ViewerCommand(const std::string& file, const ViewerEnvironment& env) {
  if (env.display.empty() && env.wayland_display.empty()) return {};
  const bool video = fs::path(file).extension() == ".mp4";
  const std::vector<std::string> programs =
      video ? std::vector<std::string>{"xdg-open", "mpv", "ffplay", "vlc"}
            : std::vector<std::string>{"xdg-open", "feh", "eog", "display", "mpv", "ffplay"};
  for (const std::string& program : programs) {
    if (OnPath(program, env.path)) return {program, file};
  }
  return {};
}

void StartDetached(const std::vector<std::string>& command) {
  if (command.empty()) throw std::invalid_argument("StartDetached: no command");
  // The grandchild reports a failed exec through this pipe; a successful exec closes it.
  int report[2];
  if (::pipe2(report, O_CLOEXEC) != 0) {
    throw std::runtime_error(std::string("pipe2: ") + std::strerror(errno));
  }
  const pid_t child = ::fork();
  if (child < 0) {
    ::close(report[0]);
    ::close(report[1]);
    throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  }
  if (child == 0) {
    // The intermediate child exits at once, so the viewer is no child of this process.
    ::setsid();
    if (::fork() != 0) ::_exit(0);
    const int null = ::open("/dev/null", O_RDWR);
    if (null >= 0) {
      ::dup2(null, 0);
      ::dup2(null, 1);
      ::dup2(null, 2);
    }
    std::vector<char*> argv;
    for (const std::string& a : command) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execvp(argv[0], argv.data());
    const int error = errno;
    [[maybe_unused]] const ssize_t n = ::write(report[1], &error, sizeof(error));
    ::_exit(127);
  }
  ::close(report[1]);
  int status = 0;
  while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
  }
  int error = 0;
  ssize_t n;
  do {
    n = ::read(report[0], &error, sizeof(error));
  } while (n < 0 && errno == EINTR);
  ::close(report[0]);
  if (n == static_cast<ssize_t>(sizeof(error))) {
    throw std::runtime_error("cannot start " + command[0] + ": " + std::strerror(error));
  }
}

}  // namespace bdrl::review
