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
  // Partial episodes the last agent process discarded: their bdrl-sim was restarted mid-way
  // (run again, never in episodes.csv).
  int64_t discarded_episodes = 0;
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

// runs/<run>/records.json: what the agent published into the run folder, written by every
// bdrl-agent process that ends by itself, after bdrl-logger acknowledged its records (or the
// wait for that ran out). bdrl-launch checks the folder's CSVs and event log against it
// (logger/record_ledger.h reads it).
struct RecordCount {
  int64_t records = 0;        // the folder holds records 0 .. records-1
  int64_t first_episode = 0;  // and training episodes first_episode .. episodes-1
  int64_t episodes = 0;
  int64_t timeline = 0, timeline_start = 0;  // this process's timeline
  int64_t published = 0, acknowledged = 0;   // by this process
  int64_t resent = 0;                        // re-sent to a logger that lacked them
  std::string unacknowledged;                // record numbers, e.g. "100-149" ("" when none)
};
// Written atomically; throws std::runtime_error when the file cannot be written.
void WriteRecordCount(const std::string& path, const RecordCount& count);

}  // namespace bdrl::agent
