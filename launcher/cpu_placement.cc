#include "launcher/cpu_placement.h"

#include <sched.h>
#include <sys/resource.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace bdrl::launcher {

CpuPlacement PlaceCpus(const std::string& mode, int sims, const std::vector<int>& allowed) {
  CpuPlacement p;
  if (mode == "off") {
    p.reason = "CPU pinning off";
    return p;
  }
  if (mode == "auto") {
    if (sims > 1) {
      p.reason = "CPU pinning: none (" + std::to_string(sims) + " sims step in parallel)";
      return p;
    }
    if (allowed.size() < 2) {
      p.reason = "CPU pinning: none (fewer than two CPUs allowed)";
      return p;
    }
    p.lockstep = {allowed.back()};
  } else {
    p.lockstep = ParseCpuList(mode);
    for (int c : p.lockstep) {
      if (!std::binary_search(allowed.begin(), allowed.end(), c)) {
        throw std::invalid_argument("--cpus: CPU " + std::to_string(c) +
                                    " is not allowed for this process (allowed " +
                                    FormatCpuList(allowed) + ")");
      }
    }
  }
  for (int c : allowed) {
    if (!std::binary_search(p.lockstep.begin(), p.lockstep.end(), c)) p.others.push_back(c);
  }
  if (p.others.empty()) p.others = allowed;
  p.reason = "CPU pinning: agent and sims on " + FormatCpuList(p.lockstep) +
             ", other services on " + FormatCpuList(p.others);
  return p;
}

bool PromoteProcess(int pid, const std::vector<int>& cpus, std::string* error) {
  // nice and affinity belong to each thread on Linux: the render thread set its own.
  std::error_code ec;
  std::filesystem::directory_iterator tasks("/proc/" + std::to_string(pid) + "/task", ec);
  if (ec) {
    *error = "pid " + std::to_string(pid) + ": " + ec.message();
    return false;
  }
  const cpu_set_t set = ToCpuSet(cpus);
  bool ok = true;
  for (const auto& task : tasks) {
    const std::string name = task.path().filename().string();
    const int tid = std::atoi(name.c_str());
    if (tid <= 0) continue;
    if (setpriority(PRIO_PROCESS, static_cast<id_t>(tid), 0) != 0 && errno != ESRCH) {
      *error = "thread " + name + ": setpriority: " + std::strerror(errno);
      ok = false;
    }
    if (!cpus.empty() && sched_setaffinity(tid, sizeof(set), &set) != 0 && errno != ESRCH) {
      *error = "thread " + name + ": sched_setaffinity: " + std::strerror(errno);
      ok = false;
    }
  }
  return ok;
}

}  // namespace bdrl::launcher
