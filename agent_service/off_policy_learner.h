// OffPolicyLearner: DDPG, TD3, SAC and TQC training. Stores every training episode in an
// episode replay with HER relabelling, updates the normalisers from a relabelled sample of each
// episode before training on it, then runs updates_per_step updates per env step collected.
// With bayes_bonus each stored step carries its normalised model uncertainty as an exploration
// bonus (TrainerConfig::bayes_bonus), whose weight decays over the training episodes.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "agent_service/learner.h"

namespace bdrl::agent {

class OffPolicyLearner final : public Learner {
 public:
  OffPolicyLearner(const TrainerConfig& config, const VectorEnv& env,
                   std::unique_ptr<OffPolicyAlgorithm> algorithm);

  void Act(const float* inputs, int n, int t, bool evaluation, float* actions) override;
  bool MeanAction(const float* inputs, int n, float* actions) override {
    algorithm_->Act(inputs, n, false, actions);
    return true;
  }
  const uint8_t* random_rows() const override {
    const auto& r = algorithm_->random_rows();
    return r.empty() ? nullptr : r.data();
  }
  QFunction* critic() override { return algorithm_.get(); }
  TargetNetworks target_networks() override { return algorithm_->target_networks(); }
  void Learn(const EpisodeBatch& batch, LearnerContext& context) override;
  // Stores the episode and updates the normalisers as for a collected one; no update.
  void AddDemonstration(const rl::Episode& episode, LearnerContext& context) override;
  TrainStats stats() const override { return algorithm_->stats(); }
  std::vector<nn::NamedTensor> State() override;
  nn::Rng& rng() override { return algorithm_->rng(); }
  rl::EpisodeReplayBuffer& replay() override { return buffer_; }

 private:
  // The bonuses b_t of env i's episode of the batch, from its U_model row; updates the mean.
  void SetBonus(const EpisodeBatch& b, int i, rl::Episode* e);

  std::unique_ptr<OffPolicyAlgorithm> algorithm_;
  double future_p_;  // HER's relabelling probability
  int learning_starts_, batch_size_;
  double updates_per_step_;
  rl::EpisodeReplayBuffer buffer_;
  double bonus_weight_;  // bayes_bonus: beta_0
  int bonus_episodes_;   // bayes_bonus_episodes
  // The running mean of U_model over the training steps stored, the bonus's unit: the bits of
  // the doubles (sum, count), so that a checkpoint keeps them exactly and a resumed run
  // normalises as an uninterrupted one.
  uint64_t u_stats_[2] = {0, 0};
  rl::TransitionBatch sample_;
  std::vector<float> inputs_, next_inputs_, scratch_obs_, scratch_goal_;
};

}  // namespace bdrl::agent
