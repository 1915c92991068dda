// SAC (Haarnoja et al. 2018, arXiv 1812.05905) with a learned temperature, as SB3 sac.py.
// The actor outputs [mu, log_std] (nn::TanhGaussian clamps log_std and computes the tanh
// log-prob correction from the pre-squash sample, not from the squashed action); twin critics
// with targets.
//
//   a' ~ pi(.|s'),  y = clip(r + gamma (min_j Q'_j(s', a') - alpha log pi(a'|s')),
//                            -1/(1-gamma), 0)                                      (Eq. 3, 7)
// (returns of rewards in [-1, 0] lie in [-1/(1-gamma), 0]: the clip bounds the targets there)
//   L_Q  = sum_j mean (Q_j(s, a) - y)^2                                       (Eq. 5)
//   L_pi = mean (alpha log pi(a~|s) - min_j Q_j(s, a~)),  a~ reparameterised  (Eq. 7, 11)
//   L_alpha = -mean log_alpha (log pi(a~|s) + target_entropy)               (Eq. 18; SB3)
//   targets  theta'_j <- (1 - tau) theta'_j + tau theta_j every target_every updates
// The actor step backpropagates through the critics to the action only (no critic weight
// grads). Alpha used in an update is the value before that update's temperature step (SB3).
// TQC (tqc.h) is this algorithm with quantile critics.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "agent_service/algorithms/actor_critic.h"
#include "agent_service/algorithms/algorithm.h"
#include "common/nn/mlp.h"
#include "common/nn/optim.h"
#include "common/nn/rng.h"
#include "common/nn/tanh_gaussian.h"

namespace bdrl::agent {

struct SacConfig {
  std::vector<int> hidden = {256, 256, 256};  // ReLU layers (SB3 256x256; HER-era 3x256)
  float actor_lr = 1e-3f;   // CleanRL/SB3 3e-4; 1e-3 as TQC+HER settings and baselines
  float critic_lr = 1e-3f;  // q_lr (CleanRL)
  float alpha_lr = 1e-3f;   // temperature lr (CleanRL: = q_lr)
  float gamma = 0.98f;      // 1 - 1/T for Fetch
  // Polyak rate per update. SB3 0.005; zoo-style TQC+HER settings use 0.05, which also trains
  // faster on the sparse point-mass tests (median 2.4k vs 2.8k env steps to 95 %).
  float tau = 0.05f;
  int target_every = 1;         // updates between target moves (baselines' cycle: 40)
  bool learn_alpha = true;      // false: alpha stays initial_alpha (e.g. 0.05 on Push)
  float initial_alpha = 1.0f;   // SB3 "auto" starts at 1.0
  float target_entropy = 0.0f;  // 0 means -action_dim (SB3 / paper heuristic)
  float log_std_min = -20.0f;   // log_std clamp (SB3)
  float log_std_max = 2.0f;
  float random_eps = 0.0f;  // exploration: w.p. this a uniform random action (DDPG+HER's 0.3)
  bool clip_target = true;  // clip y to [-1/(1-gamma), 0]; the entropy bonus alpha * H
                            // can push the soft value slightly above 0, which is clipped
  // TQC: quantiles per critic (M). 0: scalar twin critics and their minimum (plain SAC).
  // rl-baselines3-zoo's TQC uses 25 (sb3_contrib n_quantiles).
  int quantiles = 0;
  // TQC: quantiles dropped per critic from the pooled target (d; 0 <= d < M), the zoo's
  // top_quantiles_to_drop_per_net 2: 2 (M - d) of the 2M target quantiles are kept.
  int drop_per_net = 2;
};

class Sac : public OffPolicyAlgorithm {
 public:
  // @throws std::invalid_argument on empty inputs or actions, initial_alpha <= 0,
  // target_every < 1, or quantiles != 0 (quantile critics are Tqc's).
  Sac(int input_dim, int action_dim, SacConfig config, uint64_t seed);

  std::string name() const override { return "sac"; }
  // explore: a ~ pi(.|s); otherwise the deterministic tanh(mu).
  void Act(const float* inputs, int n, bool explore, float* actions) override;
  // Samples a ~ pi(.|s) with log pi(a|s) (n values), for tests and diagnostics.
  void Sample(const float* inputs, int n, float* actions, float* log_probs);
  void Update(const NormalizedBatch& batch) override;
  // The twin minimum.
  void QValues(const float* inputs, const float* actions, int n, float* q) override;
  TrainStats stats() const override { return stats_; }
  std::vector<nn::NamedTensor> State() override;
  nn::Rng& rng() override { return rng_; }
  TargetNetworks target_networks() override {
    return {&actor_, {&critics_.q1_target(), &critics_.q2_target()}, config_.gamma, name()};
  }
  const SacConfig& config() const { return config_; }
  float alpha() const;

 protected:
  // The actor and twin critics of critic_outputs values each (TQC: M quantiles), drawn from
  // seed in that order; checks what Sac and Tqc share.
  Sac(int input_dim, int action_dim, SacConfig config, uint64_t seed, int critic_outputs);
  // Eq. 5: both critics regress onto the soft target at a fresh a' ~ pi(.|s').
  virtual void UpdateCritics(const NormalizedBatch& batch, float alpha);
  // dL_pi/da for sa_ = [s, a~] into grad_action_, and L_pi into stats_, through the twin minimum
  // (Eq. 7).
  virtual void CriticActionGrad(const NormalizedBatch& batch, float alpha);
  // Runs the actor on n rows and samples with policy; returns the policy's (n x k) action.
  void SamplePolicy(const float* inputs, int n, nn::TanhGaussian* policy);

  int input_dim_, action_dim_;
  SacConfig config_;
  float target_entropy_;
  nn::Rng rng_;
  nn::Mlp actor_;
  TwinCritic critics_;
  nn::TanhGaussian policy_, next_policy_;  // samples at s and at s'
  nn::Matrix log_alpha_ = nn::Matrix::Zero(1, 1), log_alpha_grad_ = nn::Matrix::Zero(1, 1);
  std::unique_ptr<nn::Adam> actor_adam_, alpha_adam_;
  TrainStats stats_;
  // Batch-sized workspaces: no allocation after the first Update of a given batch size.
  nn::Matrix sa_, grad_q_, grad_action_, grad_log_prob_, grad_out_, q_min_, q1_;
  nn::Matrix target_;        // TQC's truncated quantile targets
  nn::Matrix q_sa_, q_out_;  // QValues' own workspaces

 private:
  void UpdateActor(const NormalizedBatch& batch, float alpha);
  void UpdateAlpha();
};

}  // namespace bdrl::agent
