// Pieces shared by the actor-critic algorithms (DDPG, TD3, SAC, TQC; PPO uses LayerSizes):
// network shapes, Bellman targets, the deterministic actor step, the twin critic step,
// baselines-style exploration and the checkpoint tensor list.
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
