// The uncertainty.* keys of a run's configuration, and how bdrl-uncertainty's settings follow
// from a run's config.yaml: the keys it shares with the agent (task, seed, her, her_k,
// energy_priority, energy_clip, checkpoint_every, bayes_lockstep, run_name) and its own section.
// bdrl-agent writes both into the run's config.yaml; bdrl-uncertainty --config reads it back.
#pragma once

#include <string>
#include <vector>

#include "agent_service/agent_options.h"
#include "agent_service/config_schema.h"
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
};

// Binds the uncertainty.* keys.
void AddUncertaintyKeys(agent::ConfigSchema* schema, UncertaintyOptions* options);
// Every key of a run: the agent's and uncertainty.*; what a run's config.yaml holds.
agent::ConfigSchema MakeRunSchema(agent::AgentOptions* agent, UncertaintyOptions* uncertainty);
// Range checks of uncertainty.* (and its rules with the agent's keys); throws agent::ConfigError
// naming the key.
void ValidateUncertaintyOptions(const agent::AgentOptions& agent, const UncertaintyOptions& u);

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
// Throws agent::ConfigError for a task whose state length is unknown while state_dim is 0.
UncertaintySettings ResolveUncertainty(const agent::AgentOptions& agent,
                                       const UncertaintyOptions& u);
// The state length of `task` for B_phi: FetchReach 13, FetchPush/PickAndPlace/Slide 28; 0 when
// unknown.
int TaskStateDim(const std::string& task);

}  // namespace bdrl::uncertainty
