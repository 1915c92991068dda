// CPU lists ("0,2", "1-3") and thread affinity, shared by bdrl-launch (which pins processes)
// and bdrl-uncertainty (which pins its serving and training threads separately).
#pragma once

#include <sched.h>

#include <string>
#include <vector>

namespace bdrl {

// The CPUs this thread may run on (sched_getaffinity), ascending.
std::vector<int> AllowedCpus();

// "3", "0,2", "1-3,6" -> ascending unique CPU numbers; throws std::invalid_argument naming
// the bad part.
std::vector<int> ParseCpuList(const std::string& list);

// "0-1,3" for the log.
std::string FormatCpuList(const std::vector<int>& cpus);

// The set of `cpus` for sched_setaffinity (numbers outside 0..CPU_SETSIZE-1 are left out).
cpu_set_t ToCpuSet(const std::vector<int>& cpus);

// Restricts the calling thread to `cpus` (empty: leaves it as it is). False if the kernel
// refuses (a CPU outside the process's cgroup, for example).
bool PinThisThread(const std::vector<int>& cpus);

}  // namespace bdrl
