// PpoLearner: PPO on each batch of lockstep episodes (one rollout of T = max_steps steps per
// env). Acting records the rollout rows; the normalisers learn from the batch after the update,
// so a rollout is normalised with the statistics it was collected with.
#pragma once

#include <memory>
#include <vector>

#include "agent_service/learner.h"

namespace bdrl::agent {

class PpoLearner final : public Learner {
 public:
  PpoLearner(const TrainerConfig& config, const VectorEnv& env,
             std::unique_ptr<OnPolicyAlgorithm> algorithm);

  // Training steps fill rollout row t (inputs, sampled action, log-prob, value); evaluation
  // steps leave the rollout as it is.
  void Act(const float* inputs, int n, int t, bool evaluation, float* actions) override;
  // A replaced (Bayesian) action is foreign: the policy did not sample it, and its behaviour
  // density is not known (the selector's chain). Its row keeps the executed action, its
  // log-probability under the current policy and the foreign flag; ppo.foreign_actions decides
  // whether the surrogate uses it. Rows the policy kept stay as Act wrote them.
  void ActionsReplaced(const float* inputs, const float* actions, const int8_t* source, int n,
                       int t, bool evaluation) override;
  void Learn(const EpisodeBatch& batch, LearnerContext& context) override;
  // A rollout of uniform random actions would hold no inputs, log-probs or values of the
  // policy: PPO starts with its own samples.
  bool TakesRandomEpisodes() const override { return false; }
  // As the off-policy learner's: PPO never samples the replay, but the episode's relabelled
  // states move the normalisers, and checkpoints keep it.
  void AddDemonstration(const rl::Episode& episode, LearnerContext& context) override;
  TrainStats stats() const override { return algorithm_->stats(); }
  std::vector<nn::NamedTensor> State() override { return algorithm_->State(); }
  nn::Rng& rng() override { return algorithm_->rng(); }
  // Holds the demonstrations only.
  rl::EpisodeReplayBuffer& replay() override { return replay_; }

 private:
  std::unique_ptr<OnPolicyAlgorithm> algorithm_;
  int input_dim_, action_dim_;
  double future_p_;  // HER's relabelling probability, for the demonstrations' normaliser sums
  rl::EpisodeReplayBuffer replay_;
  // The rollout, rows t * n + i. Steps that act uniformly at random (random_episodes) leave
  // their rows as the previous training batch wrote them.
  std::vector<float> inputs_, log_prob_, value_;
  std::vector<uint8_t> foreign_;       // rows whose executed action the selector chose
  std::vector<float> sampled_action_;  // unclipped samples: their log-probs are what PPO stored
  std::vector<float> eval_log_prob_, eval_value_;  // evaluation steps' outputs, unused
  std::vector<float> scratch_obs_, scratch_goal_, last_inputs_;
  // The rollout being collected: `pending_` of rollout_batches() batches, each as n more envs
  // (rows t * (K n) + k n + i). A checkpoint does not hold a partial rollout.
  Rollout rollout_;
  int pending_ = 0;
  std::vector<float> last_logp_, zeros_, replaced_logp_, replaced_value_;
};

}  // namespace bdrl::agent
