// The interfaces the trainer drives. Inputs are always normalised [observation, goal] rows
// (the trainer owns the normalisers); actions are in [-1, 1]. No LCM here.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/nn/rng.h"
#include "common/nn/tensor.h"

namespace bdrl::nn {
class Mlp;
}  // namespace bdrl::nn

namespace bdrl::agent {

// The networks of an algorithm's own Bellman target, for the Bayesian mechanism's variants
// that read them (policy_snapshot_t): the actor that gives a' (SAC, TQC: [mu, log_std], whose
// tanh(mu) is taken; TD3, DDPG: the target actor) and the target critics Q'_j.
struct TargetNetworks {
  nn::Mlp* actor = nullptr;  // null: none (PPO)
  std::vector<nn::Mlp*> critics;
  float gamma = 0.0f;
  std::string algorithm;  // name(): sac, tqc, td3, ddpg
};

// Losses and diagnostics of the newest update (training_stats_t fields).
struct TrainStats {
  int64_t updates = 0;  // gradient updates so far
  double actor_loss = 0.0;
  double critic_loss = 0.0;  // mean of the twin critics; PPO: value loss
  double mean_q = 0.0;       // PPO: mean value estimate
  double alpha = 0.0;        // SAC temperature
  double entropy = 0.0;      // policy entropy estimate (nats)
};

// One normalised minibatch of transitions (rows aligned; no done flags: truncation only).
struct NormalizedBatch {
  int size = 0;
  const float* inputs = nullptr;       // size x input_dim, normalised [o_t, g]
  const float* next_inputs = nullptr;  // size x input_dim, normalised [o_{t+1}, g]
  const float* actions = nullptr;      // size x action_dim
  const float* rewards = nullptr;      // size
};

// An action-value function: what the critic check of the Bayesian selector consults.
class QFunction {
 public:
  virtual ~QFunction() = default;
  // q[i] = Q(s_i, a_i) for n rows, as the actor's objective reads the critics (DDPG: Q; TD3 and
  // SAC: the twin minimum; TQC: the mean of all quantiles). Draws nothing.
  virtual void QValues(const float* inputs, const float* actions, int n, float* q) = 0;
};

// DDPG, TD3, SAC and TQC.
class OffPolicyAlgorithm : public QFunction {
 public:
  virtual std::string name() const = 0;
  // explore = true adds the algorithm's own exploration (noise, random actions, sampling);
  // explore = false is the deterministic policy of evaluation episodes.
  virtual void Act(const float* inputs, int n, bool explore, float* actions) = 0;
  // One gradient update (critics, and the actor / temperature when due).
  virtual void Update(const NormalizedBatch& batch) = 0;
  virtual TrainStats stats() const = 0;
  // Every entry a checkpoint needs (update count, networks, targets, optimiser state), pointing
  // at the algorithm's own state, so that nn::LoadTensors restores it in place.
  virtual std::vector<nn::NamedTensor> State() = 0;
  // The exploration and sampling stream, checkpointed so a resumed run continues exactly.
  virtual nn::Rng& rng() = 0;
  // The networks of the algorithm's own target (read only).
  virtual TargetNetworks target_networks() = 0;
  // Which rows of the last exploring Act became uniform random actions (random_eps), one
  // flag per row; empty before the first. For the Bayesian mechanism's diagnostics and its
  // kept exploration, which leaves random actions as they are.
  const std::vector<uint8_t>& random_rows() const { return random_rows_; }

 protected:
  std::vector<uint8_t> random_rows_;
};

// One PPO rollout: T steps of N envs, row t * N + i.
struct Rollout {
  int num_steps = 0;               // T
  int num_envs = 0;                // N
  std::vector<float> inputs;       // T*N x input_dim
  std::vector<float> actions;      // T*N x action_dim, the actions actually executed
  std::vector<float> log_probs;    // T*N, log pi_old(a|s) of the executed action
  std::vector<float> values;       // T*N, V_old(s)
  std::vector<float> rewards;      // T*N
  std::vector<float> last_values;  // N, V(s_T): bootstrap on truncation (time limit)
  // T*N or empty: 1 where the executed action was chosen by the Bayesian selector, not sampled
  // by the policy (log_probs then holds the current policy's log-density of it).
  std::vector<uint8_t> foreign;
};

// PPO.
class OnPolicyAlgorithm {
 public:
  virtual ~OnPolicyAlgorithm() = default;
  virtual std::string name() const = 0;
  // Samples (explore) or takes the mean action; also returns log pi(a|s) and V(s).
  virtual void Act(const float* inputs, int n, bool explore, float* actions, float* log_probs,
                   float* values) = 0;
  // log pi(a|s) and V(s) of given actions (executed actions the policy did not sample).
  virtual void Evaluate(const float* inputs, const float* actions, int n, float* log_probs,
                        float* values) = 0;
  virtual void Update(const Rollout& rollout) = 0;
  virtual TrainStats stats() const = 0;
  virtual std::vector<nn::NamedTensor> State() = 0;  // as OffPolicyAlgorithm::State
  virtual nn::Rng& rng() = 0;                        // as OffPolicyAlgorithm::rng
  // Episode batches (of all envs) collected into one rollout before an update.
  virtual int rollout_batches() const { return 1; }
};

}  // namespace bdrl::agent
