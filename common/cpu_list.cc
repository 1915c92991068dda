#include "common/cpu_list.h"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <stdexcept>

namespace bdrl {
namespace {

int ParseCpu(const std::string& s, const std::string& list) {
  size_t used = 0;
  int cpu = -1;
  try {
    cpu = std::stoi(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (s.empty() || used != s.size() || cpu < 0 || cpu >= CPU_SETSIZE) {
    throw std::invalid_argument("bad CPU '" + s + "' in CPU list '" + list + "'");
  }
  return cpu;
}

}  // namespace

std::vector<int> AllowedCpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<int> cpus;
  if (sched_getaffinity(0, sizeof(set), &set) != 0) return cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &set)) cpus.push_back(c);
  }
  return cpus;
}

std::vector<int> ParseCpuList(const std::string& list) {
  std::vector<int> cpus;
  size_t start = 0;
  while (start <= list.size()) {
    const size_t comma = std::min(list.find(',', start), list.size());
    const std::string part = list.substr(start, comma - start);
    const size_t dash = part.find('-');
    if (dash == std::string::npos) {
      cpus.push_back(ParseCpu(part, list));
    } else {
      const int lo = ParseCpu(part.substr(0, dash), list);
      const int hi = ParseCpu(part.substr(dash + 1), list);
      if (hi < lo)
        throw std::invalid_argument("bad range '" + part + "' in CPU list '" + list + "'");
      for (int c = lo; c <= hi; ++c) cpus.push_back(c);
    }
    start = comma + 1;
  }
  std::sort(cpus.begin(), cpus.end());
  cpus.erase(std::unique(cpus.begin(), cpus.end()), cpus.end());
  return cpus;
}

std::string FormatCpuList(const std::vector<int>& cpus) {
  std::string out;
  for (size_t i = 0; i < cpus.size();) {
    size_t j = i;
    while (j + 1 < cpus.size() && cpus[j + 1] == cpus[j] + 1) ++j;
    if (!out.empty()) out += ",";
    out += std::to_string(cpus[i]);
    if (j > i) out += "-" + std::to_string(cpus[j]);
    i = j + 1;
  }
  return out;
}

cpu_set_t ToCpuSet(const std::vector<int>& cpus) {
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int c : cpus) {
    if (c >= 0 && c < CPU_SETSIZE) CPU_SET(c, &set);
  }
  return set;
}

bool PinThisThread(const std::vector<int>& cpus) {
  if (cpus.empty()) return true;
  const cpu_set_t set = ToCpuSet(cpus);
  return pthread_setaffinity_np(pthread_self(), sizeof(set), &set) == 0;
}

}  // namespace bdrl
