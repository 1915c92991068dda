// The messages of a finished episode, built from the rollout loop's EpisodeBatch: the summary
// every episode publishes, and the full per-step data (states, actions, rewards, the Bayesian
// mechanism's sources and uncertainties) the uncertainty service learns from.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "agent_service/episode_batch.h"
#include "bdrl/episode_data_t.hpp"
#include "bdrl/episode_summary_t.hpp"

namespace bdrl::agent {

// What labels every summary of a run.
struct EpisodeLabels {
  std::string run_id, task, algorithm;
  bool bayes = false;
  int64_t seed = 0;
};

// Spearman's rank correlation of paired samples (average ranks for ties); 0 for fewer than three
// pairs or a constant sample.
double SpearmanCorrelation(const std::vector<double>& x, const std::vector<double>& y);

// Env i's episode of b: its return, final success and means over its T steps of the
// uncertainties and of the Bayesian-action indicator (1/T sum_t x_t, summed term by term).
// env_steps and wall_time_s are the run's so far; utime the message time.
episode_summary_t MakeEpisodeSummary(const EpisodeBatch& b, int i, bool evaluation,
                                     const EpisodeLabels& labels, int64_t env_steps,
                                     double wall_time_s, int64_t utime);

// Env i's episode of b step by step; desired_goal keeps the goal's first three values.
episode_data_t MakeEpisodeData(const EpisodeBatch& b, int i, const std::string& run_id,
                               int64_t utime);

}  // namespace bdrl::agent
