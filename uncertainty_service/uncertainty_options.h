// The uncertainty.* keys of a run's configuration, and how bdrl-uncertainty's settings follow
// from a run's config.yaml: the run keys it shares with the agent (task, seed, bayes, her,
// her_k, energy_priority, energy_clip, checkpoint_every, bayes_lockstep, runs_dir, run_name)
// and its own section. bdrl-agent writes both into the run's config.yaml (and checks every key);
// bdrl-uncertainty --config reads back the keys it uses and needs no agent code for it.
#pragma once

#include <string>
#include <vector>

#include <cstdint>

#include "common/config_schema.h"
#include "rl/replay_buffer.h"
#include "uncertainty_service/lockstep.h"
#include "uncertainty_service/uncertainty_server.h"

namespace bdrl::uncertainty {

// Defaults are the service's own (those of a bare bdrl-uncertainty).
struct UncertaintyOptions {
  int state_dim = 0;  // 0: from the task (FetchReach 13, the others 28)
  int mc_samples = EstimatorConfig{}.mc_samples;
  bool fixed_dropout = !BayesianNetworkConfig{}.concrete_dropout;
  float dropout = BayesianNetworkConfig{}.dropout;
  int warmup_episodes = UncertaintyServerConfig{}.warmup_episodes;
  int warmup_updates = UncertaintyServerConfig{}.warmup_updates;
  std::vector<int> hidden = BayesianNetworkConfig{}.hidden;
  int return_hidden = BayesianNetworkConfig{}.return_hidden;
  int batch_size = BayesianTrainerConfig{}.batch_size;
  double updates_per_episode = 50;  // update budget per episode seen (0: unlimited, async only)
  double lockstep_gap = LockstepConfig{}.gap_s;
  double lockstep_wait = LockstepConfig{}.wait_s;
  int stats_every = 5;  // episodes between BAYES_TRAIN messages
  // The selector's use of the spread over dropout samples: "lower" (pessimistic, kappa > 0
  // penalises it), "upper" (optimistic: it is a bonus) or "thompson" (one dropout sample omega
  // per env and episode, acted on greedily: UncertaintyEstimator::ThompsonSample).
  std::string selector = "lower";
  float kappa = EstimatorConfig{}.kappa;
  float margin = SelectorConfig{}.advantage_margin;  // m of the advantage score, return units
  // What the return head learns: "mc" (the Monte-Carlo G_t) or "critic" (the agent's
  // bootstrapped r + gamma Q'(s', pi(s'))); the action head: "executed" (return-weighted
  // executed actions) or "policy" (the policy's action). The non-defaults read the agent's
  // networks from a policy_snapshot_t every snapshot_every training episodes.
  std::string return_target = "mc";
  std::string action_target = "executed";
  int snapshot_every = 50;
};

// The variants need the agent's networks (policy_snapshot_t): the agent publishes them only then.
inline bool NeedsPolicySnapshots(const UncertaintyOptions& u) {
  return u.return_target != "mc" || u.action_target != "executed";
}

// The run keys bdrl-uncertainty follows, under the agent's names; the defaults are the agent's
// (tests/agent_service/run_schema_test.cc holds them equal).
struct RunKeys {
  std::string task = "FetchReach";
  std::string runs_dir = "runs";
  std::string run_name;
  int64_t seed = 1;
  bool bayes = false;
  bool her = true;
  int her_k = 4;
  rl::EnergyPriority energy_priority;
  int checkpoint_every = 100;
  bool bayes_lockstep = true;
};

// Binds the uncertainty.* keys.
void AddUncertaintyKeys(ConfigSchema* schema, UncertaintyOptions* options);
// Binds the run keys of RunKeys (for bdrl-uncertainty; the agent binds them to its own fields).
void AddRunKeys(ConfigSchema* schema, RunKeys* keys);
// Range checks of uncertainty.* (and its rule with bayes_lockstep when `lockstep` is on);
// throws ConfigError naming the key.
void ValidateUncertaintyOptions(const UncertaintyOptions& u, bool lockstep);
// Reads a run's config.yaml (or any config of the run) into `keys` and `u`: the run keys and
// uncertainty.*; other keys are the agent's, which checks them. Throws ConfigError naming a bad
// or unknown uncertainty.* key.
void ReadRunConfig(const std::string& path, RunKeys* keys, UncertaintyOptions* u);

// bdrl-uncertainty's settings for a run.
struct UncertaintySettings {
  UncertaintyServerConfig server;  // state_dim resolved, seed, run id, HER and EBP as the agent
  std::string checkpoint;          // <runs_dir>/<run_name>/bayes.bnn when run_name is set
  int checkpoint_every = 100;
  int stats_every = 5;
  double updates_per_episode = 50;
  bool lockstep = false;
  LockstepConfig lockstep_config;
};
// Throws ConfigError for a task whose state length is unknown while state_dim is 0.
UncertaintySettings ResolveUncertainty(const RunKeys& run, const UncertaintyOptions& u);
// The state length of `task` for B_phi: FetchReach 13, FetchPush/PickAndPlace/Slide 28; 0 when
// unknown.
int TaskStateDim(const std::string& task);

}  // namespace bdrl::uncertainty
