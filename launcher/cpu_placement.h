// CPU placement of a run's processes, with no LCM in it. The agent and its sims work in
// lockstep: the agent sends a batch of commands and waits, the sim steps and waits. Two
// processes on two cores then pay a cross-core wake-up on every step (about 1 ms per round on
// an idle vCPU of this VM, measured in docs/performance.md), which costs Reach a third of its
// LCM throughput. Pinned to one core the two alternate without that cost and lose nothing,
// since they never run at the same time. The other services (logger, uncertainty trainer,
// renderer) get the remaining cores, so they never steal the lockstep core.
#pragma once

#include <string>
#include <vector>

#include "common/cpu_list.h"

namespace bdrl::launcher {

using bdrl::AllowedCpus;
using bdrl::FormatCpuList;
using bdrl::ParseCpuList;

struct CpuPlacement {
  std::vector<int> lockstep;  // agent and sims (empty: not pinned)
  std::vector<int> others;    // logger, uncertainty, renderer (empty: not pinned)
  std::string reason;         // one line for the launch log
};

// mode "off": nothing pinned. "auto": with one sim and at least two allowed CPUs, the lockstep
// gets the last allowed CPU and the others the rest; several sims step their envs in parallel,
// so they are left unpinned. Otherwise a CPU list: the lockstep gets it (every sim and the
// agent, whatever the number of sims), the others the allowed CPUs outside it (all of them when
// none is left). Throws std::invalid_argument for a bad list or a CPU outside `allowed`.
CpuPlacement PlaceCpus(const std::string& mode, int sims, const std::vector<int>& allowed);

// Every thread of process `pid` at nice 0, on `cpus` (empty: affinity left as it is): for
// bdrl-render finishing its queue after the agent has ended, when nothing of the run competes
// with it any more. Lowering a nice value needs CAP_SYS_NICE; false, with *error saying what the
// kernel refused, when a thread could not be changed.
bool PromoteProcess(int pid, const std::vector<int>& cpus, std::string* error);

}  // namespace bdrl::launcher
