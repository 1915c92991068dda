// Learner: what the rollout loop (Trainer) delegates to the kind of training, the off-policy
// one (OffPolicyLearner: HER replay, update-to-data ratio) or PPO's (PpoLearner: on-policy
// rollouts). The loop drives the envs, normalises inputs and publishes; the learner acts, learns
// from each finished training batch and owns the algorithm's checkpoint parts.
#pragma once

#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "agent_service/algorithms/algorithm.h"
#include "agent_service/episode_batch.h"
#include "agent_service/vector_env.h"
#include "rl/normalizer.h"
#include "rl/replay_buffer.h"

namespace bdrl::agent {

struct TrainerConfig;

// Normalised [o, g] rows of n observations and goals.
void NormalizeInputs(const rl::ObservationNormalizer& obs_norm,
                     const rl::ObservationNormalizer& goal_norm, const float* obs,
                     const float* goal, int n, float* inputs);

// The loop's state a learner reads and updates: the input normalisers, the trainer's random
// stream (the loop's random actions and the learner's HER draws, in run order) and the update
// counters of training_stats_t.
struct LearnerContext {
  rl::ObservationNormalizer& obs_norm;
  rl::ObservationNormalizer& goal_norm;
  std::mt19937_64& rng;
  int64_t& updates;
  double& update_seconds;
  void NormalizeInputs(const float* obs, const float* goal, int n, float* inputs) const {
    agent::NormalizeInputs(obs_norm, goal_norm, obs, goal, n, inputs);
  }
};

// Stores episode in replay, then updates the normalisers' sums from a relabelled sample of it
// (future_p: HER's relabelling probability), before any training on it; no Recompute.
// obs and goal are the caller's scratch rows.
void StoreEpisode(const rl::Episode& episode, double future_p, rl::EpisodeReplayBuffer* replay,
                  LearnerContext& context, std::vector<float>* obs, std::vector<float>* goal);

class Learner {
 public:
  virtual ~Learner() = default;
  // The policy's actions at step t for n rows of normalised inputs; evaluation: deterministic.
  virtual void Act(const float* inputs, int n, int t, bool evaluation, float* actions) = 0;
  // The Bayesian selector replaced Act's actions at step t: the executed actions of the n
  // envs, and where each came from (rl::kSourceBayes: replaced; else Act's own).
  virtual void ActionsReplaced(const float* /*inputs*/, const float* /*actions*/,
                               const int8_t* /*source*/, int /*n*/, int /*t*/,
                               bool /*evaluation*/) {}
  // Whether random_episodes apply: the first training episodes act uniformly at random.
  // On-policy learning cannot use them (its rollout needs the policy's own samples).
  virtual bool TakesRandomEpisodes() const { return true; }
  // The policy's mean (deterministic) action for n rows; false when this kind offers none.
  // Draws nothing.
  virtual bool MeanAction(const float* /*inputs*/, int /*n*/, float* /*actions*/) { return false; }
  // Flags of the rows of the last exploring Act that were uniform random actions; null: none.
  virtual const uint8_t* random_rows() const { return nullptr; }
  // The action-value critic the critic check consults; null: none.
  virtual QFunction* critic() { return nullptr; }
  // The networks of the algorithm's own target; an empty actor: none (PPO).
  virtual TargetNetworks target_networks() { return {}; }
  // Learns from a finished training batch (and updates the normalisers).
  virtual void Learn(const EpisodeBatch& batch, LearnerContext& context) = 0;
  // Trainer::AddDemonstration.
  virtual void AddDemonstration(const rl::Episode& episode, LearnerContext& context) = 0;
  virtual TrainStats stats() const = 0;
  // Checkpoint parts: the algorithm's entries (pointing at its own state, restored in place),
  // its random stream, and the replay (every kind keeps one, so checkpoints share one layout).
  virtual std::vector<nn::NamedTensor> State() = 0;
  virtual nn::Rng& rng() = 0;
  virtual rl::EpisodeReplayBuffer& replay() = 0;
};

// The learner of config.algorithm: PPO's for "ppo" (needs on_policy), else the off-policy one
// (needs off_policy). Throws std::invalid_argument when the needed algorithm is missing.
std::unique_ptr<Learner> MakeLearner(const TrainerConfig& config, const VectorEnv& env,
                                     std::unique_ptr<OffPolicyAlgorithm> off_policy,
                                     std::unique_ptr<OnPolicyAlgorithm> on_policy);

}  // namespace bdrl::agent
