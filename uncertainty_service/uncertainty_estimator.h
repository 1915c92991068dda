// UncertaintyEstimator: the paper's three uncertainties and the selector's candidate scores for
// a batch of envs, from one batched pass of T dropout samples per env (N*T rows).
//   Eq. 7   a_hat = (1/T) sum_t a_hat_t
//   Eq. 8   U_model = (1/T) sum_t ||a_hat_t - a_hat||^2
//   Eq. 9   U_aleatoric = (1/T) sum_t sigma_t^2 (k-vector; its mean is reported)
//   Eq. 10  U_reward = KL(E || R), R = (1/T) sum_t R_t(. | s, a_hat_t)
//   Eq. 11  E = (1/M) sum_m R(. | s, a_m), a_m ~ N(0, sigma_E^2 I) clipped to [-1, 1]
//   Score   f(a) = E_{R(.|s,a)}[G] - kappa * std_t(E_{R_t(.|s,a)}[G])   (+ kappa: upper_bound)
//   Advantage score (what the selector uses, docs/method.md "The selector"), paired over the T
//   samples that share their return-head masks across candidates:
//           d_t(a) = Q_t(a) - Q_t(a_pi),  Q_t(a) = E_{R_t(.|s,a)}[G]
//           g(a)   = mean_t d_t(a) - kappa * std_t d_t(a)       (g(a_pi) = 0)
// Candidates per env, in this order: a_pi, a_hat, J proposals a' = clip(a_hat_t + sigma_t .* eps)
// for a random sample t, M random actions a_m.
#pragma once

#include <vector>

#include "common/nn/rng.h"
#include "common/nn/tensor.h"
#include "uncertainty_service/bayesian_network.h"

namespace bdrl::uncertainty {

/// Eq. 8: U_model = (1/T) sum_t ||a_hat_t - a_hat||^2 over the T x k sampled actions of one
/// state; writes Eq. 7's mean a_hat (1 x k) into *mean (reused: no allocation once sized).
float ModelUncertainty(const nn::ConstMatrixRef& samples, nn::Matrix* mean);

struct EstimatorConfig {
  int mc_samples = 20;             // T
  int random_actions = 16;         // M, for the expected distribution E (Eq. 11)
  float random_action_std = 0.5f;  // sigma_E
  int proposals = 4;               // J
  float kappa = 1.0f;              // score penalty on the spread over samples
  // false: the lower confidence bounds above (pessimism, the default); true: upper bounds,
  // mean + kappa * std, so where the network is unsure it is tried (optimism in the face of
  // uncertainty, the exploration reading of the paper).
  bool upper_bound = false;
  // Thompson sampling: ThompsonSample() replaces proposal 0 of each env by the action of one
  // dropout sample omega held for the whole episode, scored by the same omega.
  bool thompson = false;
};

struct EnvEstimate {
  float u_model = 0.0f;         // Eq. 8
  float u_aleatoric = 0.0f;     // Eq. 9, mean over action dims
  float u_reward = 0.0f;        // Eq. 10
  float policy_score = 0.0f;    // f(a_pi)
  float mean_score = 0.0f;      // f(a_hat)
  float mean_advantage = 0.0f;  // g(a_hat): lower confidence bound of a_hat's advantage over a_pi
};

class UncertaintyEstimator {
 public:
  /// @throws std::invalid_argument on T < 1, M < 1 or J < 1.
  UncertaintyEstimator(BayesianNetwork& net, const EstimatorConfig& config);

  /// state (n x state_dim), prev_action and policy_action (n x k), row-major.
  void Estimate(const float* state, const float* prev_action, const float* policy_action, int n,
                nn::Rng& rng);

  const EnvEstimate& estimate(int env) const { return estimates_[static_cast<size_t>(env)]; }
  /// Eq. 7 mean action of env (k values).
  /// Thompson sampling (selector "thompson"; Russo et al. 2018, "A Tutorial on Thompson
  /// Sampling", applied to MC-dropout weights as one posterior sample): one weight sample omega
  /// per env and episode, its masks drawn from seeds[e], so every step of an episode acts on
  /// the same omega. Writes proposal 0 of env e as a_omega (the action head under omega, Eq. 6)
  /// and its advantage Q_omega(a_omega) - Q_omega(a_pi) by the return head under the same
  /// omega; the other proposals get advantage -inf, so a greedy selector executes a_omega or
  /// a_pi. Call after Estimate with the same inputs; draws nothing from Estimate's rng.
  void ThompsonSample(const float* state, const float* prev_action, const float* policy_action,
                      int n, const uint64_t* seeds);

  const float* mean_action(int env) const { return &mean_action_(env, 0); }
  const float* proposal(int env, int j) const {
    return &proposals_(env * config_.proposals + j, 0);
  }
  const float* proposal_scores(int env) const {
    return &proposal_scores_[static_cast<size_t>(env * config_.proposals)];
  }
  /// g(a'_j) of env's J proposals: lower confidence bounds of their advantage over a_pi.
  const float* proposal_advantages(int env) const {
    return &proposal_advantages_[static_cast<size_t>(env * config_.proposals)];
  }
  const EstimatorConfig& config() const { return config_; }

 private:
  void EstimateEnv(int env, const float* policy_action, nn::Rng& rng);
  // Writes f and g of candidates [0, count) from the EvaluateAll probabilities (candidate 0 is
  // a_pi, the reference of g).
  void Scores(const nn::ConstMatrixRef& probs, int count, float* f, float* g);

  BayesianNetwork& net_;
  EstimatorConfig config_;
  std::vector<EnvEstimate> estimates_;
  nn::Matrix x_, mean_action_, sample_mean_, proposals_, candidates_, expected_, sample_returns_;
  std::vector<float> policy_returns_;
  std::vector<float> proposal_scores_, proposal_advantages_, scores_, advantages_;
  ReturnHeadEvaluator evaluator_;
  // ThompsonSample's masks (n rows per layer), its candidates and their evaluator.
  std::vector<nn::Matrix> trunk_masks_, head_masks_, return_masks_;
  nn::Matrix thompson_x_, thompson_action_, thompson_policy_;
  std::vector<float> thompson_q_;  // Q_omega(a_omega) per env
  ReturnHeadEvaluator thompson_evaluator_;
};

}  // namespace bdrl::uncertainty
