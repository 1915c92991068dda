// DDPG (Lillicrap et al. 2016, arXiv 1509.02971) with the HER-era settings of OpenAI baselines
// (Plappert et al. 2018; rl-references section 2): deterministic actor pi(s) = tanh(.), critic
// Q(s, a), target networks, Gaussian + uniform-random exploration and an action L2 penalty.
//
//   critic   y = clip(r + gamma Q'(s', pi'(s')), -1/(1-gamma), 0)      (Alg. 1; pitfall 5)
//            L_Q = mean (Q(s, a) - y)^2
//   actor    L_pi = -mean Q(s, pi(s)) + action_l2 mean pi(s)^2        (Eq. 6; baselines)
//   targets  theta' <- (1 - tau) theta' + tau theta  every target_every updates (Alg. 1)
// Inputs are normalised [o, g] rows; the critic sees [o, g, a]. No done flags (pitfall 4).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "agent_service/algorithm.h"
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
  // baselines' once-per-cycle polyak update (rl-references section 2).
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

// Helpers shared with TD3 and SAC.
// The [in, hidden..., out] layer list.
std::vector<int> LayerSizes(int in, const std::vector<int>& hidden, int out);
// ReLU actor [o, g] -> tanh action, and ReLU critic [o, g, a] -> Q.
nn::MlpConfig DeterministicActorConfig(int input_dim, int action_dim,
                                       const std::vector<int>& hidden);
nn::MlpConfig CriticConfig(int input_dim, int action_dim, const std::vector<int>& hidden);
// a followed by b (one optimiser or one Polyak update over two networks).
std::vector<nn::Parameter> JoinParameters(std::vector<nn::Parameter> a,
                                          const std::vector<nn::Parameter>& b);

// y_i = r_i + gamma * next_q_i, clipped to [-1/(1-gamma), 0] when clip (pitfall 5).
void BellmanTargets(const float* rewards, const float* next_q, int n, float gamma, bool clip,
                    float* targets);

// Writes [inputs | actions] rows (n x (input_dim + action_dim)) into sa.
void ConcatInputsActions(const float* inputs, int input_dim, const float* actions, int action_dim,
                         int n, nn::Matrix* sa);

// Deterministic policy gradient step (DDPG Eq. 6, TD3 Eq. 4 with Q_1):
//   L_pi = -mean Q(s, pi(s)) + action_l2 mean pi(s)^2,
// backpropagated through the critic without its weight gradients, then one Adam step on the
// actor. Returns L_pi. sa, grad_q and grad_action are the caller's batch-sized workspaces.
double DeterministicActorStep(const NormalizedBatch& b, int input_dim, int action_dim,
                              float action_l2, nn::Mlp& actor, nn::Mlp& critic, nn::Adam& adam,
                              nn::Matrix* sa, nn::Matrix* grad_q, nn::Matrix* grad_action);

struct CriticStepStats {
  double loss = 0.0, mean_q = 0.0;  // averaged over the critics
};
// Regresses both critics of sa = [s, a] onto the same targets (TD3 Eq. 10, SAC Eq. 5) with one
// Adam over both (SB3).
CriticStepStats TwinCriticStep(const nn::Matrix& sa, const nn::Matrix& targets, nn::Mlp& critic1,
                               nn::Mlp& critic2, nn::Adam& adam, nn::Matrix* grad_q);

// baselines' random_eps exploration (pitfall 11), shared by DDPG, TD3 and SAC: with probability
// eps the action row (action_dim floats) becomes a uniform action in [-1, 1]^k. Draws nothing
// when eps = 0, so a config without it keeps the random stream of one that never had it.
void MaybeUniformAction(float eps, nn::Rng& rng, float* row, int action_dim);

// baselines _get_actions, the exploration of DDPG and TD3: per row, Gaussian noise of std
// `sigma` on each component, clipped to [-1, 1], then MaybeUniformAction(random_eps).
void GaussianExploration(float sigma, float random_eps, nn::Rng& rng, nn::MatrixMap actions);

// The checkpoint entries of an actor-critic algorithm: the update count `updates` (int64),
// then `extra`, the parameter lists and each optimiser's state under its prefix.
std::vector<nn::NamedTensor> ActorCriticState(
    int64_t* updates, std::vector<nn::NamedTensor> extra,
    const std::vector<const std::vector<nn::Parameter>*>& params,
    const std::vector<std::pair<nn::Adam*, std::string>>& optimisers);

}  // namespace bdrl::agent
