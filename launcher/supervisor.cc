#include "launcher/supervisor.h"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <thread>

#include "common/cpu_list.h"

namespace bdrl::launcher {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::vector<char*> CArgs(const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  return args;
}

// Waits up to timeout_s for pid to exit; true with *status when it did.
bool WaitFor(pid_t pid, double timeout_s, int* status) {
  const double deadline = Now() + timeout_s;
  while (true) {
    const pid_t r = waitpid(pid, status, WNOHANG);
    if (r == pid || (r < 0 && errno == ECHILD)) return true;
    if (Now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));  // exit poll interval
  }
}

}  // namespace

std::string DescribeStatus(int s) {
  if (WIFEXITED(s)) return "exit " + std::to_string(WEXITSTATUS(s));
  if (WIFSIGNALED(s)) {
    return "signal " + std::to_string(WTERMSIG(s)) + " (" + strsignal(WTERMSIG(s)) + ")";
  }
  return "status " + std::to_string(s);
}

Supervisor::~Supervisor() { StopAll(); }

size_t Supervisor::Add(ServiceSpec spec) {
  if (spec.argv.empty()) throw std::invalid_argument("service " + spec.name + ": empty argv");
  services_.push_back(Service{std::move(spec)});
  return services_.size() - 1;
}

void Supervisor::Start(size_t index) {
  Service& s = services_.at(index);
  if (s.pid > 0) return;
  std::vector<char*> args = CArgs(s.spec.argv);
  const cpu_set_t cpus = ToCpuSet(s.spec.cpus);  // before fork: the child only makes the call
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed for " + s.spec.name);
  if (pid == 0) {
    // Child: only async-signal-safe calls plus setenv before exec.
    if (s.spec.own_process_group) setpgid(0, 0);
    prctl(PR_SET_PDEATHSIG, SIGTERM);  // a killed launcher leaves no orphans
    if (getppid() != parent) _exit(126);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    if (!s.spec.log_path.empty()) {
      const int fd = open(s.spec.log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      const int null_fd = open("/dev/null", O_RDONLY);
      if (fd >= 0) {
        dup2(fd, STDOUT_FILENO);
        dup2(fd, STDERR_FILENO);
      }
      if (null_fd >= 0) dup2(null_fd, STDIN_FILENO);
    }
    for (const auto& [k, v] : s.spec.env) setenv(k.c_str(), v.c_str(), 1);
    if (!s.spec.cpus.empty() && sched_setaffinity(0, sizeof(cpus), &cpus) != 0) {
      static const char kMsg[] = "bdrl-launch: sched_setaffinity failed; running unpinned\n";
      (void)!write(STDERR_FILENO, kMsg, sizeof(kMsg) - 1);
    }
    execv(args[0], args.data());
    _exit(127);
  }
  if (s.spec.own_process_group) setpgid(pid, pid);  // both sides, so no race on kill(-pid)
  s.pid = pid;
  s.stopped = false;
  s.restart_at = -1.0;
  s.alive_at = -1.0;  // the clock starts at the first Poll (the caller's clock)
  s.hung = false;
  ++s.starts;
}

size_t Supervisor::IndexOf(pid_t pid) const {
  for (size_t i = 0; i < services_.size(); ++i) {
    if (services_[i].pid == pid && pid > 0) return i;
  }
  return SIZE_MAX;
}

bool Supervisor::MarkAlive(pid_t pid, double now_s) {
  for (Service& s : services_) {
    if (s.pid == pid && pid > 0) {
      s.alive_at = now_s;
      return true;
    }
  }
  return false;
}

std::vector<SupervisorEvent> Supervisor::Poll(double now_s) {
  std::vector<SupervisorEvent> events;
  for (size_t i = 0; i < services_.size(); ++i) {
    Service& s = services_[i];
    if (s.pid > 0 && s.spec.hang_timeout_s > 0 && !s.hung && !s.stopped) {
      if (s.alive_at < 0) s.alive_at = now_s;
      if (now_s - s.alive_at > s.spec.hang_timeout_s) {
        s.hung = true;
        kill(s.spec.own_process_group ? -s.pid : s.pid, SIGKILL);
        events.push_back({SupervisorEvent::Kind::kHung, i, 0, s.restarts});
      }
    }
    if (s.pid > 0) {
      int status = 0;
      // A SIGKILLed child exits promptly; wait a little for it, never unboundedly.
      const bool reaped =
          s.hung ? WaitFor(s.pid, 2.0, &status) : waitpid(s.pid, &status, WNOHANG) == s.pid;
      if (!reaped) continue;
      s.pid = -1;
      s.last_status = status;
      if (s.stopped) continue;
      SupervisorEvent e{SupervisorEvent::Kind::kExited, i, status, s.restarts};
      if (s.spec.restart && s.restarts < s.spec.max_restarts) {
        e.will_restart = true;
        s.restart_at = now_s + s.spec.restart_delay_s;
      } else if (s.spec.restart) {
        e.kind = SupervisorEvent::Kind::kGaveUp;
      }
      events.push_back(e);
    }
    if (s.pid <= 0 && s.restart_at >= 0 && now_s >= s.restart_at && !s.stopped) {
      ++s.restarts;
      const int restarts = s.restarts;
      Start(i);
      s.restarts = restarts;
      events.push_back({SupervisorEvent::Kind::kRestarted, i, 0, s.restarts});
    }
  }
  return events;
}

int Supervisor::Stop(size_t index) {
  Service& s = services_.at(index);
  s.stopped = true;
  s.restart_at = -1.0;
  if (s.pid <= 0) return -1;
  const pid_t target = s.spec.own_process_group ? -s.pid : s.pid;
  int status = 0;
  kill(target, SIGTERM);
  kill(target, SIGCONT);  // a stopped (SIGSTOP) service handles the SIGTERM only once running
  if (!WaitFor(s.pid, s.spec.stop_timeout_s, &status)) {
    kill(target, SIGKILL);
    waitpid(s.pid, &status, 0);
  } else if (s.spec.own_process_group) {
    kill(target, SIGKILL);  // anything the service left in its group
  }
  s.pid = -1;
  s.last_status = status;
  return status;
}

std::vector<std::string> Supervisor::StopAll() {
  std::vector<std::string> order;
  for (size_t i = services_.size(); i-- > 0;) {
    services_[i].restart_at = -1.0;
    if (services_[i].pid > 0) {
      order.push_back(services_[i].spec.name);
      Stop(i);
    }
    services_[i].stopped = true;
  }
  return order;
}

int RunCapture(const std::vector<std::string>& argv, std::string* out,
               const std::function<void(const std::string&)>& on_line) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe failed");
  std::vector<char*> args = CArgs(argv);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed for " + argv[0]);
  if (pid == 0) {
    close(fds[0]);
    dup2(fds[1], STDOUT_FILENO);
    execv(args[0], args.data());
    _exit(127);
  }
  close(fds[1]);
  char buffer[4096];
  ssize_t n;
  while ((n = read(fds[0], buffer, sizeof(buffer))) != 0) {
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    const size_t start = out->size();
    out->append(buffer, static_cast<size_t>(n));
    if (!on_line) continue;
    // Lines completed by this read: from the last newline before it on.
    size_t from = start == 0 ? std::string::npos : out->rfind('\n', start - 1);
    from = from == std::string::npos ? 0 : from + 1;
    for (size_t nl; (nl = out->find('\n', from)) != std::string::npos; from = nl + 1) {
      on_line(out->substr(from, nl - from));
    }
  }
  close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return status;
}

}  // namespace bdrl::launcher
