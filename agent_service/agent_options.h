// Everything bdrl-agent can be configured with, bound to flat config keys ("sac.gamma",
// "trainer.episodes", "task", ...), and the factory that builds the algorithm.
#pragma once

#include <memory>
#include <string>

#include "agent_service/algorithms/algorithm.h"
#include "agent_service/algorithms/ddpg.h"
#include "agent_service/algorithms/ppo.h"
#include "agent_service/algorithms/sac.h"
#include "agent_service/algorithms/td3.h"
#include "agent_service/algorithms/tqc.h"
#include "agent_service/trainer.h"
#include "common/config_schema.h"

namespace bdrl::agent {

struct AgentOptions {
  std::string task = "FetchReach";     // FetchReach, FetchPush, FetchPickAndPlace, FetchSlide
  std::string reward_type = "sparse";  // sparse (the paper's tasks) or dense (DenseRewardEnv)
  int envs = 2;                        // envs driven in lockstep (ids env_id_offset..+envs-1)
  int env_id_offset = 0;               // first env id used on the sim network
  std::string runs_dir = "runs";       // runs/<run_name>/ holds config, checkpoints, logs
  std::string run_name;                // "": MakeRunName(..., RunStamp(start)), run_identity.h
  int checkpoint_every = 100;          // training episodes between checkpoints (and at exit)
  int sim_timeout_ms = 100;            // wait per attempt for a bdrl-sim reply
  int sim_attempts = 30;               // attempts before the run stops naming the env id
  int bayes_timeout_ms = 20;           // wait for bdrl-uncertainty before a degraded step
  // Deterministic Bayes runs (bdrl-uncertainty --lockstep; bdrl-launch reads this key too). A
  // reply may then wait for the service's training, so the agent waits up to
  // bayes_lockstep_timeout_ms (bayes_timeout_ms again after a miss, until a reply comes back).
  bool bayes_lockstep = true;
  int bayes_lockstep_timeout_ms = 10000;
  TrainerConfig trainer;
  DdpgConfig ddpg;
  Td3Config td3;
  SacConfig sac;
  PpoConfig ppo;
};

// Binds every field of `options` to its key.
ConfigSchema MakeAgentSchema(AgentOptions* options);
// Checks cross-field rules (known task and algorithm, positive sizes); throws ConfigError.
void ValidateAgentOptions(const AgentOptions& options);

// Fills the keys of trainer.bayes_mechanism's preset that `given` (the config as read, before
// the schema's defaults) does not name, and replaces "auto" by the mechanism it stands for. A
// run without Bayes is left as it is. Throws ConfigError on an unknown mechanism or "bonus"
// with PPO.
void ResolveBayesMechanism(const FlatConfig& given, AgentOptions* options);

struct AlgorithmPair {
  std::unique_ptr<OffPolicyAlgorithm> off_policy;
  std::unique_ptr<OnPolicyAlgorithm> on_policy;
};
AlgorithmPair MakeAlgorithm(const AgentOptions& options, int input_dim, int action_dim);

}  // namespace bdrl::agent
