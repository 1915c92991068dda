// DDPG (Lillicrap et al. 2016, arXiv 1509.02971) with the HER-era settings of OpenAI baselines
// (Plappert et al. 2018): deterministic actor pi(s) = tanh(.), critic
// Q(s, a), target networks, Gaussian + uniform-random exploration and an action L2 penalty.
//
//   critic   y = clip(r + gamma Q'(s', pi'(s')), -1/(1-gamma), 0)      (Alg. 1)
//            L_Q = mean (Q(s, a) - y)^2
//   actor    L_pi = -mean Q(s, pi(s)) + action_l2 mean pi(s)^2        (Eq. 6; baselines)
//   targets  theta' <- (1 - tau) theta' + tau theta  every target_every updates (Alg. 1)
// Inputs are normalised [o, g] rows; the critic sees [o, g, a]. No done flags: episodes only
// truncate.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "agent_service/algorithms/algorithm.h"
#include "common/nn/mlp.h"
#include "common/nn/optim.h"
#include "common/nn/rng.h"

namespace bdrl::agent {

struct DdpgConfig {
  std::vector<int> hidden = {256, 256, 256};  // ReLU hidden layers of actor and critic (3x256)
  float actor_lr = 1e-3f;                     // pi_lr
  float critic_lr = 1e-3f;                    // Q_lr
  float gamma = 0.98f;                        // 1 - 1/T for T = 50
  // Polyak rate per Update(). baselines uses polyak 0.95 (tau 0.05) once per cycle of 40
  // updates; here the target moves after every update (one per env step at UTD 1). 0.05 per
  // update, as zoo-style TQC+HER settings, tracks faster than baselines (about 0.00128 per
  // update would match its time constant); SB3 uses 0.005. On the point-mass tests 0.05
  // reached 95 % success in a median 1.6k env steps, 0.005 in 2k.
  float tau = 0.05f;
  // Updates between target moves. 1: after every update (above); 40 with tau 0.05 is
  // baselines' once-per-cycle polyak update.
  int target_every = 1;
  float action_l2 = 1.0f;   // actor loss += action_l2 * mean(pi^2)
  float noise_eps = 0.2f;   // exploration: a + N(0, noise_eps^2), clipped to [-1, 1]
  float random_eps = 0.3f;  // then with this probability a uniform random action (per row)
  bool clip_target = true;  // clip y to [-1/(1-gamma), 0] (rewards are in [-1, 0])
};

class Ddpg : public OffPolicyAlgorithm {
 public:
  Ddpg(int input_dim, int action_dim, DdpgConfig config, uint64_t seed);

  std::string name() const override { return "ddpg"; }
  void Act(const float* inputs, int n, bool explore, float* actions) override;
  void Update(const NormalizedBatch& batch) override;
  void QValues(const float* inputs, const float* actions, int n, float* q) override;
  TrainStats stats() const override { return stats_; }
  std::vector<nn::NamedTensor> State() override;
  nn::Rng& rng() override { return rng_; }
  TargetNetworks target_networks() override {
    return {&actor_target_, {&critic_target_}, config_.gamma, name()};
  }
  const DdpgConfig& config() const { return config_; }

 private:
  void UpdateCritic(const NormalizedBatch& batch);
  void UpdateActor(const NormalizedBatch& batch);

  int input_dim_, action_dim_;
  DdpgConfig config_;
  nn::Rng rng_;
  nn::Mlp actor_, critic_, actor_target_, critic_target_;
  // Parameter lists, built once (parameters() allocates names).
  std::vector<nn::Parameter> actor_params_, critic_params_, actor_target_params_,
      critic_target_params_;
  std::unique_ptr<nn::Adam> actor_adam_, critic_adam_;
  TrainStats stats_;
  // Workspaces sized by the batch: no allocation after the first Update of a given batch size.
  nn::Matrix sa_, target_, grad_q_, grad_action_;
  nn::Matrix q_sa_;  // QValues' own workspace, so it never resizes the update's
};

}  // namespace bdrl::agent
