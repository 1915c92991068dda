#include "agent_service/run_summary.h"

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "common/run_identity.h"

namespace bdrl::agent {

void SummarizeReturns(const std::vector<double>& r, const std::vector<char>& s, RunSummary* out) {
  const size_t n = r.size(), last = std::min<size_t>(100, n);
  double all = 0, tail = 0, tail_success = 0;
  for (size_t i = 0; i < n; ++i) all += r[i];
  for (size_t i = n - last; i < n; ++i) {
    tail += r[i];
    tail_success += s[i];
  }
  out->mean_return_all = n ? all / static_cast<double>(n) : 0.0;
  out->mean_return_last100 = last ? tail / static_cast<double>(last) : 0.0;
  out->success_last100 = last ? tail_success / static_cast<double>(last) : 0.0;
}

void WriteRunSummary(const std::string& path, const RunSummary& s) {
  // Ordered: the identity first, then the numbers, as a reader scans it.
  nlohmann::ordered_json j;
  j["run_name"] = s.run_name;
  j["task"] = s.task;
  j["algorithm"] = s.algorithm;
  j["bayes"] = s.bayes;
  j["seed"] = s.seed;
  j["config_fnv1a64"] = s.config_fnv1a64;
  j["git_revision"] = s.git_revision;
  j["episodes"] = s.episodes;
  j["env_steps"] = s.env_steps;
  j["grasped_episodes"] = s.grasped_episodes;
  j["discarded_episodes"] = s.discarded_episodes;
  j["mean_return_all"] = s.mean_return_all;
  j["mean_return_last100"] = s.mean_return_last100;
  j["success_last100"] = s.success_last100;
  j["eval_episodes"] = s.eval_episodes;
  j["eval_success"] = s.eval_success;
  j["eval_return"] = s.eval_return;
  j["wall_s"] = s.wall_s;
  j["env_steps_per_s"] = s.env_steps_per_s;
  std::ofstream out(path);
  out << j.dump(2) << "\n";
  out.close();
  if (!out) throw std::runtime_error("cannot write " + path);
}

void WriteRecordCount(const std::string& path, const RecordCount& c) {
  nlohmann::ordered_json j;
  j["records"] = c.records;
  j["first_episode"] = c.first_episode;
  j["episodes"] = c.episodes;
  j["timeline"] = c.timeline;
  j["timeline_start"] = c.timeline_start;
  j["published"] = c.published;
  j["acknowledged"] = c.acknowledged;
  j["resent"] = c.resent;
  j["unacknowledged"] = c.unacknowledged;
  WriteFileAtomically(path, j.dump(2) + "\n");
}

}  // namespace bdrl::agent
