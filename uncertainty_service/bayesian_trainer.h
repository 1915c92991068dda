// BayesianTrainer: trains B_phi from the agent's episodes (docs/method.md, "Training").
//   Action + aleatoric heads: weighted heteroscedastic Gaussian NLL toward the executed action,
//     sum_k (a_k - a_hat_k)^2 / (2 sigma_k^2) + log(sigma_k^2) / 2, a_hat = tanh(f_mu / delta),
//     weights w = min(exp(beta (G_t - mean G in batch)), w_max).
//   Return head: cross-entropy of R(. | s, a_t) against the two-hot projection of G_t.
// Variants (docs/method.md, "Variants of the mechanism"): critic_return_target replaces G_t by
// the agent's bootstrapped y = clip(r + gamma Q'(s', pi(s')), -1/(1-gamma), 0), and
// policy_action_target the executed action by pi(s, g') with weight 1 (policy_targets.h), once
// a policy snapshot is held; before that both fall back to the defaults (TrainStats says so).
// The action weights stay those of G_t either way.
//   Weight decay lambda (Adam's L2): the KL to the Gaussian prior omega ~ N(0, sigma^2).
// Inputs are normalised with the service's own ObservationNormalizer pair, updated as the
// agent updates its pair (a relabelled sample of each new episode, then Recompute).
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "common/nn/optim.h"
#include "common/nn/serialize.h"
#include "rl/normalizer.h"
#include "rl/replay_tensors.h"
#include "uncertainty_service/bayesian_network.h"
#include "uncertainty_service/hindsight_return_replay.h"
#include "uncertainty_service/policy_targets.h"

namespace bdrl::uncertainty {

struct BayesianTrainerConfig {
  int batch_size = 256;                  // transitions per update
  float lr = 1e-3f;                      // Adam step size
  float weight_decay = 1e-4f;            // lambda: KL to the Gaussian weight prior
  float beta = 1.0f;                     // advantage temperature of the action weights
  float w_max = 20.0f;                   // action weight cap
  int her_k = 4;                         // future_p = 1 - 1/(1+k); 0 turns HER off
  rl::EnergyPriority energy_priority;    // as the agent's replay (fraction 0: uniform)
  int64_t buffer_transitions = 1000000;  // replay capacity (the agent's default)
  int max_steps = 50;                    // T of every episode
  bool critic_return_target = false;     // uncertainty.return_target: critic
  bool policy_action_target = false;     // uncertainty.action_target: policy
};

struct TrainStats {
  double action_loss = 0.0;  // weighted heteroscedastic NLL
  double return_loss = 0.0;  // cross-entropy of the return head
  // A variant's target was configured but no policy snapshot was held: the default one ran.
  bool return_fallback = false, action_fallback = false;
};

class BayesianTrainer {
 public:
  BayesianTrainer(BayesianNetwork& net, int obs_dim, int goal_dim,
                  const BayesianTrainerConfig& config, uint64_t seed);

  /// Stores the episode and updates the normalisers. @throws std::invalid_argument on sizes.
  void AddEpisode(const rl::Episode& episode);
  /// Forgets the k newest episodes of the replay and counts `episodes` episodes from now on (a
  /// resumed agent went back to its checkpoint). The normalisers keep what they learnt from the
  /// dropped episodes, and the weights what they were trained on. Returns the episodes dropped.
  int RollBack(int64_t episodes, int k);
  /// One Adam step on a HER batch from the replay (requires an episode).
  TrainStats Update();
  /// One Adam step on given rows: x = [s, a_prev] (B x in), executed actions (B x k), returns G.
  /// return_target (B; null: G) is what the return head learns; action_target (B x k; null:
  /// the executed action, weighted by G) what the action head learns, with weight 1.
  TrainStats UpdateOnBatch(const nn::ConstMatrixRef& x, const nn::ConstMatrixRef& action,
                           const float* return_to_go, const float* return_target = nullptr,
                           const float* action_target = nullptr);
  /// Adopts the agent's networks for the variants' targets after PolicyTargets::Load's checks.
  SnapshotProblem LoadPolicySnapshot(const PolicySnapshot& s, const std::string& run_id,
                                     std::string* error) {
    return policy_targets_.Load(s, run_id, error);
  }
  const PolicyTargets& policy_targets() const { return policy_targets_; }
  /// The batch of the last Update() (for tests and diagnostics).
  const ReturnBatch& last_batch() const { return batch_; }

  /// x = [obs_norm(obs), goal_norm(goal), prev_action] for n rows.
  void NormalizeInputs(const float* obs, const float* goal, const float* prev_action, int n,
                       float* x) const;

  int64_t episodes() const { return episodes_; }
  int64_t updates() const { return updates_; }
  double future_p() const { return future_p_; }
  const HindsightReturnReplay& replay() const { return replay_; }
  const rl::ObservationNormalizer& obs_normalizer() const { return obs_norm_; }
  const rl::ObservationNormalizer& goal_normalizer() const { return goal_norm_; }
  nn::Adam& optimizer() { return adam_; }

  /// Checkpoint tensors beyond B_phi's weights: the normalisers, the episode and update counts,
  /// Adam's moments, the random stream and the replay, so a restarted or resumed service draws
  /// the batches it would have drawn. `file` null: this trainer's state, to save (refreshed by
  /// this call; ReleaseState frees the replay's copy afterwards). Otherwise the layout of that
  /// file, to load (it sizes the replay).
  std::vector<nn::NamedTensor> State(const std::vector<nn::TensorInfo>* file = nullptr);
  /// Call after LoadTensors filled State(file)'s entries. Decodes everything before applying
  /// any of it. @throws std::runtime_error or std::invalid_argument on bad values or sizes.
  void LoadedState();
  void ReleaseState() { replay_state_.Release(); }

 private:
  BayesianNetwork& net_;
  BayesianTrainerConfig config_;
  double future_p_;
  HindsightReturnReplay replay_;
  rl::ObservationNormalizer obs_norm_, goal_norm_;
  std::mt19937_64 rng_;
  nn::Adam adam_;
  ReturnBatch batch_;
  PolicyTargets policy_targets_;
  std::vector<float> bootstrapped_, policy_actions_;  // the variants' targets of a batch
  std::vector<float> scratch_obs_, scratch_goal_;
  nn::Workspace x_, weights_, grad_mu_, grad_log_var_, grad_raw_, head_in_, targets_, grad_logits_,
      grad_features_;
  int64_t episodes_ = 0, updates_ = 0;
  // State()'s entries.
  std::vector<uint64_t> obs_norm_state_, goal_norm_state_, rng_state_;  // doubles as bits
  int64_t episodes_state_ = 0, updates_state_ = 0;
  rl::ReplayTensors replay_state_;
};

}  // namespace bdrl::uncertainty
