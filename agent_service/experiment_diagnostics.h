// What bdrl-experiment reports beside success and return: behaviour statistics over a window
// of episodes (object tasks: how often the object moved, how close the gripper came to it,
// where the gripper ended), and scripted FetchPush demonstrations for the diagnosis "can the
// learner use good data?".
#pragma once

#include <cstdint>
#include <cstdio>
#include <random>
#include <string>

#include "agent_service/trainer.h"
#include "bdrl/episode_data_t.hpp"
#include "bdrl/episode_summary_t.hpp"
#include "bdrl/evaluation_result_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "rl/replay_buffer.h"
#include "sim_service/fetch_env.h"

namespace bdrl::agent {

// Sums over the episodes of one window. The behaviour sums count only the episodes added with
// their data (with_data of them); object tasks: obs[3..5] is the object, obs[6..8] the object
// relative to the gripper (docs/tasks.md).
struct DiagnosticsWindow {
  int episodes = 0, successes = 0, moved = 0, with_data = 0;
  double return_sum = 0.0, closest_sum = 0.0, grip_goal_sum = 0.0, travel_sum = 0.0;
  double grip_end[3] = {0.0, 0.0, 0.0};

  // Counts the episode; with `data` also its behaviour: the object moved when its achieved
  // goal ends more than 2 cm from where it began.
  void Add(const episode_summary_t& summary, const episode_data_t* data);
  double success_share() const {
    return episodes > 0 ? static_cast<double>(successes) / episodes : 0.0;
  }
  double mean_return() const { return episodes > 0 ? return_sum / episodes : 0.0; }
  double moved_share() const {
    return with_data > 0 ? static_cast<double>(moved) / with_data : 0.0;
  }
  double mean_closest() const { return with_data > 0 ? closest_sum / with_data : 0.0; }
  double mean_grip_goal() const { return with_data > 0 ? grip_goal_sum / with_data : 0.0; }
  double mean_travel() const { return with_data > 0 ? travel_sum / with_data : 0.0; }
};

// One progress line (with its newline): `what`, the training episodes so far, the window's
// shares and means, the last training statistics and the seconds since the start.
std::string FormatWindow(const char* what, int64_t train_episodes, const DiagnosticsWindow& w,
                         const training_stats_t& last, double elapsed_s);

// Everything bdrl-experiment prints, to `out`: a "train" line every `report_every` training
// episodes and an "eval " line after every evaluation, each over the episodes since its
// previous line, and the one-line results of the other steps.
class ExperimentDiagnostics : public TrainerObserver {
 public:
  ExperimentDiagnostics(bool has_object, int report_every, double start_s, std::FILE* out = stdout);

  void OnEpisode(const episode_summary_t& summary, const episode_data_t* data) override;
  void OnTrainStats(const training_stats_t& stats) override { last_stats_ = stats; }
  void OnEvaluation(const evaluation_result_t&) override { Report("eval ", &eval_); }

  void ReportCheckpoint(const std::string& path, const evaluation_result_t& r);
  void ReportDemonstrations(int count, double noise, int successes);
  void ReportFinal(int64_t episodes, const evaluation_result_t& r, double elapsed_s);

  const DiagnosticsWindow& train_window() const { return train_; }
  const DiagnosticsWindow& eval_window() const { return eval_; }

 private:
  void Report(const char* what, DiagnosticsWindow* w);

  bool has_object_;
  int report_every_;
  double start_s_;
  std::FILE* out_;
  int64_t train_episodes_ = 0;
  DiagnosticsWindow train_, eval_;
  training_stats_t last_stats_{};
};

// A scripted FetchPush episode (sim::ScriptedPush) of `env` reset with `seed`, each action
// replaced by a uniform random one with probability `noise` (draws from rng). *success: the
// final step's.
rl::Episode PushDemonstration(sim::FetchEnv& env, uint64_t seed, double noise, std::mt19937_64& rng,
                              bool* success);

// Stores `count` PushDemonstrations in the trainer's replay, their random stream seeded from
// the run's seed and their episode seeds far from the training ones; returns how many
// succeeded.
int AddPushDemonstrations(int count, double noise, int64_t run_seed, Trainer* trainer);

}  // namespace bdrl::agent
