// Supervisor: the child processes of one run, with no LCM in it. Starts each service with its
// output in a log file (and, for services, in a process group of its own so a terminal Ctrl-C
// reaches only the launcher), restarts a service that dies within a bounded budget, and stops
// everything in reverse order of addition, SIGTERM first and SIGKILL after a timeout. A service
// with a hang timeout that has not been reported alive (MarkAlive, on each of its heartbeats)
// for that long is killed (SIGKILL: a hung process may not handle SIGTERM) and then restarted
// like one that died.
#pragma once

#include <sys/types.h>

#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace bdrl::launcher {

struct ServiceSpec {
  std::string name;               // unique, e.g. "bdrl-sim#0"
  std::string heartbeat_service;  // heartbeat_t.service to wait for ("" = none)
  std::vector<std::string> argv;  // argv[0] is the executable path
  std::string log_path;           // stdout and stderr appended here ("" = inherited)
  std::vector<std::pair<std::string, std::string>> env;  // set in the child
  bool own_process_group = true;  // false for a program that needs the terminal
  bool restart = true;            // false: the agent, the dashboard (their exit is reported)
  int max_restarts = 3;           // restarts allowed over the whole run
  double restart_delay_s = 1.0;   // wait between an exit and the restart
  double stop_timeout_s = 10.0;   // SIGTERM, then SIGKILL after this long
  double hang_timeout_s = 0.0;    // > 0: killed when not alive for this long (0: never)
  std::vector<int> cpus;          // CPU affinity set in the child before exec (empty: inherited)
};

struct SupervisorEvent {
  enum class Kind { kExited, kRestarted, kGaveUp, kHung };
  Kind kind;
  size_t index;               // into the services, in Add order
  int status = 0;             // wait status of the exit (kExited, kGaveUp)
  int restarts = 0;           // restarts so far
  bool will_restart = false;  // kExited: a restart is scheduled
};

// "exit 3", "signal 9 (Killed)".
std::string DescribeStatus(int wait_status);

class Supervisor {
 public:
  Supervisor() = default;
  ~Supervisor();  // stops whatever still runs
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  size_t Add(ServiceSpec spec);
  // Forks and execs service `index`; throws std::runtime_error when fork fails. A failed exec
  // shows as an exit with status 127.
  void Start(size_t index);
  // Reaps exited children, kills hung ones and performs due restarts; `now_s` is a monotonic
  // clock (the one MarkAlive uses).
  std::vector<SupervisorEvent> Poll(double now_s);
  // The service with this pid showed it is alive (a heartbeat arrived); false: no such child.
  bool MarkAlive(pid_t pid, double now_s);
  // Stops one service (SIGTERM, then SIGKILL after its timeout); returns its wait status, or -1
  // when it was not running. It is not restarted afterwards.
  int Stop(size_t index);
  // Stops every running service in reverse Add order (add them in start order); returns the names
  // in stop order.
  std::vector<std::string> StopAll();

  size_t size() const { return services_.size(); }
  // The running service with this pid, SIZE_MAX when none.
  size_t IndexOf(pid_t pid) const;
  const ServiceSpec& spec(size_t index) const { return services_[index].spec; }
  pid_t pid(size_t index) const { return services_[index].pid; }  // -1 when not running
  bool running(size_t index) const { return services_[index].pid > 0; }
  int restarts(size_t index) const { return services_[index].restarts; }
  int starts(size_t index) const { return services_[index].starts; }
  int last_status(size_t index) const { return services_[index].last_status; }

 private:
  struct Service {
    ServiceSpec spec;
    pid_t pid = -1;
    int starts = 0, restarts = 0, last_status = 0;
    bool stopped = false;      // stopped on purpose: never restarted
    double restart_at = -1.0;  // >= 0: a restart is due at this time
    double alive_at = -1.0;    // last sign of life (start or heartbeat); < 0: unknown
    bool hung = false;         // killed for hanging; its exit is reported as such
  };
  std::vector<Service> services_;
};

// Runs argv to completion with stdout captured (stderr inherited); returns the wait status.
// on_line, when given, gets each line of stdout (without its newline) as soon as it is read.
int RunCapture(const std::vector<std::string>& argv, std::string* out,
               const std::function<void(const std::string&)>& on_line = nullptr);

}  // namespace bdrl::launcher
