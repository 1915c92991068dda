#include "launcher/cpu_placement.h"

#include <algorithm>
#include <stdexcept>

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

}  // namespace bdrl::launcher
