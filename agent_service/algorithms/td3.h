// TD3 (Fujimoto et al. 2018, arXiv 1802.09477): DDPG with clipped double Q-learning, target
// policy smoothing and delayed policy updates (Algorithm 1).
//
//   a~ = clip(pi'(s') + clip(N(0, sigma~), -c, c), -1, 1)             (Eq. 14-15)
//   y  = clip(r + gamma min_j Q'_j(s', a~), -1/(1-gamma), 0)           (Eq. 10)
//   L_Q = sum_j mean (Q_j(s, a) - y)^2
//   every policy_delay updates: L_pi = -mean Q_1(s, pi(s)) [+ action_l2 mean pi^2],
//                               then all targets move by tau (actor and both critics)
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

namespace bdrl::agent {

struct Td3Config {
  std::vector<int> hidden = {256, 256, 256};  // ReLU layers (paper 400x300; HER-era 3x256)
  float actor_lr = 1e-3f;                     // paper and SB3 1e-3
  float critic_lr = 1e-3f;
  float gamma = 0.98f;  // 1 - 1/T for Fetch
  // Polyak rate per target update (every policy_delay updates). Paper/SB3 0.005; 0.05 as
  // zoo-style TQC+HER settings, faster on sparse goal tasks (see DdpgConfig::tau).
  float tau = 0.05f;
  int policy_delay = 2;            // actor and target updates every d critic updates
  float target_noise = 0.2f;       // sigma~ of the target policy smoothing
  float target_noise_clip = 0.5f;  // c
  float exploration_noise = 0.1f;  // Gaussian N(0, 0.1) on the behaviour action (paper)
  float random_eps = 0.0f;         // optional baselines-style uniform random actions (0: off)
  float action_l2 = 0.0f;          // optional actor penalty as DDPG+HER (0: paper)
  bool clip_target = true;         // clip y to [-1/(1-gamma), 0]
};

class Td3 : public OffPolicyAlgorithm {
 public:
  Td3(int input_dim, int action_dim, Td3Config config, uint64_t seed);

  std::string name() const override { return "td3"; }
  void Act(const float* inputs, int n, bool explore, float* actions) override;
  void Update(const NormalizedBatch& batch) override;
  void QValues(const float* inputs, const float* actions, int n, float* q) override;
  TrainStats stats() const override { return stats_; }
  std::vector<nn::NamedTensor> State() override;
  nn::Rng& rng() override { return rng_; }
  TargetNetworks target_networks() override {
    return {&actor_target_, {&critics_.q1_target(), &critics_.q2_target()}, config_.gamma, name()};
  }
  const Td3Config& config() const { return config_; }

 private:
  void UpdateCritics(const NormalizedBatch& batch);
  void UpdateActor(const NormalizedBatch& batch);

  int input_dim_, action_dim_;
  Td3Config config_;
  nn::Rng rng_;
  nn::Mlp actor_, actor_target_;
  TwinCritic critics_;
  // Parameter lists, built once (parameters() allocates names).
  std::vector<nn::Parameter> actor_params_, actor_target_params_;
  std::unique_ptr<nn::Adam> actor_adam_;
  TrainStats stats_;
  nn::Matrix sa_, next_a_, grad_q_, grad_action_;  // batch-sized workspaces
  nn::Matrix q_sa_;                                // QValues' own workspace
};

// Target policy smoothing in place on n x action_dim target actions (Eq. 14-15):
// a <- clip(a + clip(noise_std * N(0, 1), -noise_clip, noise_clip), -1, 1).
void SmoothTargetActions(float noise_std, float noise_clip, nn::Rng& rng, nn::MatrixRef actions);

}  // namespace bdrl::agent
