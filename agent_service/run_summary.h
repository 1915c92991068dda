// runs/<run>/summary.json: a finished run's identity (task, algorithm, Bayes, seed, the hash of
// its config.yaml, the code's revision) and its numbers. Report scripts read the identity from
// here rather than from the folder name.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace bdrl::agent {

struct RunSummary {
  std::string run_name, task, algorithm;
  bool bayes = false;
  int64_t seed = 0;
  std::string config_fnv1a64;  // FNV-1a 64 of the run's config.yaml bytes, hex
  std::string git_revision;    // bdrl::GitRevision() of the build
  int64_t episodes = 0, env_steps = 0, grasped_episodes = 0;
  // Over training episodes of standard starts (grasped starts are only counted above).
  double mean_return_all = 0.0, mean_return_last100 = 0.0, success_last100 = 0.0;
  int64_t eval_episodes = 0;  // the final deterministic evaluation
  double eval_success = 0.0, eval_return = 0.0;
  double wall_s = 0.0, env_steps_per_s = 0.0;
};

// Sets the mean_return_* and success_last100 fields from per-episode returns and successes.
void SummarizeReturns(const std::vector<double>& returns, const std::vector<char>& successes,
                      RunSummary* summary);
// Writes `summary` as a JSON object; throws std::runtime_error when the file cannot be written.
void WriteRunSummary(const std::string& path, const RunSummary& summary);

}  // namespace bdrl::agent
