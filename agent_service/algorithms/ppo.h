// PPO (Schulman et al. 2017, arXiv 1707.06347) with GAE (Schulman et al. 2016, arXiv
// 1506.02438), following SB3 ppo.py / CleanRL ppo_continuous_action.py.
//
//   delta_t = r_t + gamma V(s_{t+1}) - V(s_t)                                 (GAE Eq. 12)
//   A_t = sum_l (gamma lambda)^l delta_{t+l},  R_t = A_t + V(s_t)              (GAE Eq. 16)
//   ratio = pi(a|s) / pi_old(a|s)
//   L_clip = -mean min(ratio A, clip(ratio, 1 - eps, 1 + eps) A)                (PPO Eq. 7)
//   L_V = mean (V(s) - R)^2, optionally max'd with the V_old-clipped error (baselines PPO2)
//   L = L_clip + c_V L_V - c_H H                                                (PPO Eq. 9)
// with A normalised per minibatch and one global gradient-norm clip.
//
// Policy: a diagonal Gaussian N(mu(s), exp(log_std)) with a state-independent log_std.
// Squashing: none. Act() returns the *unclipped* sample and its log-prob; the environment
// executes clip(a, -1, 1) (FetchEnv and PointMassEnv clip), and the rollout stores the unclipped
// sample, so the ratio compares log-probs of the same action (SB3's convention: the clip is part
// of the environment). Actions the policy did not sample get their log-prob from Evaluate().
//
// Truncation: a rollout holds T steps per env with no terminals; the step after the
// last is bootstrapped with Rollout::last_values = V(s_T). Every Fetch episode ends by
// truncation, so a rollout must end where its episodes end (T = max_steps), or a step inside it
// would be bootstrapped from the next episode's first state.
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

struct PpoConfig {
  // tanh layers of the separate pi and V networks (SB3/CleanRL 64x64); the zoo's tuned MuJoCo
  // PPO uses 256x256, worth trying on Fetch.
  std::vector<int> hidden = {64, 64};
  float lr = 3e-4f;                 // one Adam (eps 1e-5) over pi, V and log_std
  float gamma = 0.98f;              // 1 - 1/T for Fetch (SB3 0.99)
  float gae_lambda = 0.95f;         // lambda of GAE
  float clip_range = 0.2f;          // eps of L_clip
  float clip_range_vf = 0.0f;       // > 0: clip V around V_old by this much (SB3 None = 0)
  float vf_coef = 0.5f;             // c_V on the MSE value loss (SB3)
  float ent_coef = 0.0f;            // c_H
  float max_grad_norm = 0.5f;       // global L2 clip of all gradients
  int num_epochs = 10;              // passes over each rollout
  int minibatch_size = 64;          // SB3 batch_size; the last minibatch may be smaller
  float log_std_init = 0.0f;        // initial state-independent log std (std 1)
  bool normalize_advantage = true;  // per minibatch, (A - mean) / (std + 1e-8)
  // Episode batches per rollout: an update sees rollout_batches x envs episodes of T steps
  // (SB3 collects 2048 steps per env; one batch of 2 Fetch envs is only 100).
  int rollout_batches = 1;
  // Rows whose action the Bayesian selector chose (Rollout::foreign): "exclude" leaves them out
  // of the clipped surrogate (their behaviour density is unknown, so no importance weight can
  // correct them; they still train V through the returns), "surrogate" treats them as sampled
  // by pi_old, as if pi_old(a) were their behaviour probability. "trace_cut" is V-trace with
  // weight 0 on them (rho = c = 0): out of the surrogate, no value target of their own, and
  // the GAE trace of the steps before them stops there, so no advantage carries the return
  // that followed a foreign action.
  std::string foreign_actions = "exclude";
};

// GAE over a rollout of T steps x N envs (row t * N + i) without terminals: step T-1 is
// bootstrapped with last_values[i] = V(s_T). Writes advantages and returns = A + V (T*N each).
// Rows with cut[row] != 0 (may be null) get A = 0 and return V, and end the trace before them.
void ComputeGae(const float* rewards, const float* values, const float* last_values, int T, int N,
                float gamma, float lambda, float* advantages, float* returns,
                const uint8_t* cut = nullptr);

class Ppo : public OnPolicyAlgorithm {
 public:
  Ppo(int input_dim, int action_dim, PpoConfig config, uint64_t seed);

  std::string name() const override { return "ppo"; }
  // explore: a ~ N(mu, std) (unclipped, see above); otherwise a = mu. log_probs of a, V(s).
  void Act(const float* inputs, int n, bool explore, float* actions, float* log_probs,
           float* values) override;
  void Evaluate(const float* inputs, const float* actions, int n, float* log_probs,
                float* values) override;
  void Update(const Rollout& rollout) override;
  TrainStats stats() const override { return stats_; }
  std::vector<nn::NamedTensor> State() override;
  nn::Rng& rng() override { return rng_; }
  const PpoConfig& config() const { return config_; }
  int rollout_batches() const override { return config_.rollout_batches; }

 private:
  // log N(a; mu, exp(log_std)) per row of the last actor pass into log_probs.
  void LogProbs(const nn::ConstMatrixRef& mu, const float* actions, int n, float* log_probs) const;
  void UpdateMinibatch(const Rollout& rollout, const int* rows, int m);
  // Each returns its loss and leaves its gradients in the parameters' grad tensors.
  // `used`: the rows the surrogate averages over (the others carry advantage 0).
  double PolicyLossAndGrads(const Rollout& rollout, const int* rows,
                            const nn::ConstMatrixRef& inputs, const nn::ConstMatrixRef& actions,
                            const nn::ConstMatrixRef& advantages, int used);
  double ValueLossAndGrads(const Rollout& rollout, const int* rows,
                           const nn::ConstMatrixRef& inputs);

  int input_dim_, action_dim_;
  PpoConfig config_;
  nn::Rng rng_;
  nn::Mlp actor_, critic_;
  nn::Matrix log_std_, log_std_grad_;  // 1 x k, state-independent
  std::vector<nn::Parameter> params_;
  std::unique_ptr<nn::Adam> adam_;
  TrainStats stats_;
  // Rollout-sized and minibatch-sized workspaces.
  std::vector<float> advantages_, returns_;
  std::vector<int> order_;
  nn::Workspace inputs_ws_, actions_ws_, adv_ws_, log_prob_ws_, grad_mu_ws_, grad_v_ws_, use_ws_;
  bool exclude_foreign_ = true;  // foreign_actions != "surrogate"
  bool cut_traces_ = false;      // foreign_actions == "trace_cut"
};

}  // namespace bdrl::agent
