// Pieces shared by the actor-critic algorithms (DDPG, TD3, SAC, TQC; PPO uses LayerSizes):
// network shapes, Bellman targets, the deterministic actor step, the twin critics with their
// clipped double-Q update, baselines-style exploration and the checkpoint tensor list.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "agent_service/algorithms/algorithm.h"
#include "common/nn/mlp.h"
#include "common/nn/optim.h"
#include "common/nn/rng.h"

namespace bdrl::agent {

// The [in, hidden..., out] layer list.
std::vector<int> LayerSizes(int in, const std::vector<int>& hidden, int out);
// ReLU actor [o, g] -> tanh action, and ReLU critic [o, g, a] -> Q.
nn::MlpConfig DeterministicActorConfig(int input_dim, int action_dim,
                                       const std::vector<int>& hidden);
nn::MlpConfig CriticConfig(int input_dim, int action_dim, const std::vector<int>& hidden);
// a followed by b (one optimiser or one Polyak update over two networks).
std::vector<nn::Parameter> JoinParameters(std::vector<nn::Parameter> a,
                                          const std::vector<nn::Parameter>& b);

// y_i = r_i + gamma * next_q_i, clipped to [-1/(1-gamma), 0], the range of
// returns of rewards in [-1, 0], when clip.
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

// Two critics Q_1, Q_2 of one shape over [s, a] rows and their targets Q'_1, Q'_2, trained
// together by one Adam: the twin critics of TD3, SAC and TQC. Their parameters are named
// critic1., critic2., critic1_target. and critic2_target. in checkpoints. Not copyable: the
// parameter lists and the optimiser point into the networks.
class TwinCritic {
 public:
  TwinCritic(int input_dim, int action_dim, const nn::MlpConfig& config, float lr);
  TwinCritic(const TwinCritic&) = delete;
  TwinCritic& operator=(const TwinCritic&) = delete;

  // PyTorch's default initialisation of Q_1, then Q_2, from rng; the targets become copies.
  void Init(nn::Rng& rng);
  // min(Q_1, Q_2) of the sa.rows() rows of sa = [s, a] into q.
  void Min(const nn::Matrix& sa, float* q);
  // One critic update on b with the clipped double-Q target (TD3 Eq. 10; SAC Eq. 3 with its
  // entropy term when log_prob is not null):
  //   y = r + gamma (min_j Q'_j(s', a') - alpha log_prob),  clipped as BellmanTargets,
  // a' = next_actions (b.size x action_dim), then TwinCriticStep of both critics onto y.
  CriticStepStats Update(const NormalizedBatch& b, const float* next_actions, const float* log_prob,
                         float alpha, float gamma, bool clip);
  // Q'_j <- (1 - tau) Q'_j + tau Q_j.
  void SoftUpdate(float tau);

  nn::Mlp& q1() { return q1_; }
  nn::Mlp& q2() { return q2_; }
  nn::Mlp& q1_target() { return q1_target_; }
  nn::Mlp& q2_target() { return q2_target_; }
  nn::Adam& adam() { return adam_; }
  const std::vector<nn::Parameter>& params() const { return params_; }
  const std::vector<nn::Parameter>& target_params() const { return target_params_; }

 private:
  int input_dim_, action_dim_;
  nn::Mlp q1_, q2_, q1_target_, q2_target_;
  std::vector<nn::Parameter> params_, target_params_;  // built once (parameters() allocates)
  nn::Adam adam_;
  // Batch-sized workspaces: no allocation after the first Update of a given batch size.
  nn::Matrix sa_, next_q_, targets_, grad_q_;
};

// baselines' random_eps exploration, shared by DDPG, TD3 and SAC: with probability
// eps the action row (action_dim floats) becomes a uniform action in [-1, 1]^k. Draws nothing
// when eps = 0, so a config without it keeps the random stream of one that never had it.
// Returns whether the row became a random action.
bool MaybeUniformAction(float eps, nn::Rng& rng, float* row, int action_dim);

// baselines _get_actions, the exploration of DDPG and TD3: per row, Gaussian noise of std
// `sigma` on each component, clipped to [-1, 1], then MaybeUniformAction(random_eps).
// random (null, or one flag per row): which rows became random actions.
void GaussianExploration(float sigma, float random_eps, nn::Rng& rng, nn::MatrixMap actions,
                         uint8_t* random = nullptr);

// The checkpoint entries of an actor-critic algorithm: the update count `updates` (int64),
// then `extra`, the parameter lists and each optimiser's state under its prefix.
std::vector<nn::NamedTensor> ActorCriticState(
    int64_t* updates, std::vector<nn::NamedTensor> extra,
    const std::vector<const std::vector<nn::Parameter>*>& params,
    const std::vector<std::pair<nn::Adam*, std::string>>& optimisers);

}  // namespace bdrl::agent
