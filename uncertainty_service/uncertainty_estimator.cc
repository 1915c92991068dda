#include "uncertainty_service/uncertainty_estimator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "common/nn/layers.h"

namespace bdrl::uncertainty {

using nn::ConstMatrixMap;
using nn::ConstMatrixRef;
using nn::Index;

UncertaintyEstimator::UncertaintyEstimator(BayesianNetwork& net, const EstimatorConfig& config)
    : net_(net), config_(config) {
  if (config.mc_samples < 1 || config.random_actions < 1 || config.proposals < 1) {
    throw std::invalid_argument("UncertaintyEstimator: T, M and J must be >= 1");
  }
}

void UncertaintyEstimator::Estimate(const float* state, const float* prev_action,
                                    const float* policy_action, int n, nn::Rng& rng) {
  const int t_count = config_.mc_samples, sd = net_.config().state_dim, k = net_.action_dim();
  // T copies of each env's x = [s, a_prev] as rows env * T + t: one batched pass.
  x_.resize(n * t_count, sd + k);
  for (int e = 0; e < n; ++e) {
    for (int t = 0; t < t_count; ++t) {
      const Index r = e * t_count + t;
      std::copy(state + e * sd, state + (e + 1) * sd, &x_(r, 0));
      std::copy(prev_action + e * k, prev_action + (e + 1) * k, &x_(r, sd));
    }
  }
  net_.ForwardPolicy(x_, rng);
  estimates_.resize(static_cast<size_t>(n));
  mean_action_.resize(n, k);
  proposals_.resize(n * config_.proposals, k);
  proposal_scores_.resize(static_cast<size_t>(n * config_.proposals));
  proposal_advantages_.resize(static_cast<size_t>(n * config_.proposals));
  for (int e = 0; e < n; ++e) EstimateEnv(e, policy_action + e * k, rng);
}

float ModelUncertainty(const nn::ConstMatrixRef& samples, nn::Matrix* mean) {
  mean->resize(1, samples.cols());
  *mean = samples.colwise().mean();  // Eq. 7
  return (samples.rowwise() - mean->row(0)).rowwise().squaredNorm().mean();
}

void UncertaintyEstimator::EstimateEnv(int env, const float* policy_action, nn::Rng& rng) {
  const int t_count = config_.mc_samples, k = net_.action_dim(), j_count = config_.proposals;
  const int m_count = config_.random_actions, bins = net_.support().num_bins();
  const ConstMatrixMap actions(net_.action().data() + env * t_count * k, t_count, k);
  const ConstMatrixMap log_var(net_.log_var().data() + env * t_count * k, t_count, k);
  EnvEstimate& out = estimates_[static_cast<size_t>(env)];

  // Eq. 7 and Eq. 8.
  out.u_model = ModelUncertainty(actions, &sample_mean_);
  mean_action_.row(env) = sample_mean_;
  // Eq. 9: (1/T) sum_t sigma_t^2, then the mean over the k action dims.
  out.u_aleatoric = log_var.array().exp().mean();

  // Candidates: a_pi, a_hat, J proposals, M random actions.
  candidates_.resize(2 + j_count + m_count, k);
  candidates_.row(0) = ConstMatrixMap(policy_action, 1, k);
  candidates_.row(1) = mean_action_.row(env);
  for (int j = 0; j < j_count; ++j) {
    const int t = std::min(static_cast<int>(nn::UniformFloat(rng) * t_count), t_count - 1);
    for (int d = 0; d < k; ++d) {
      const float sigma = std::exp(0.5f * log_var(t, d));
      const auto eps = static_cast<float>(nn::StandardNormal(rng));
      candidates_(2 + j, d) = std::clamp(actions(t, d) + sigma * eps, -1.0f, 1.0f);
    }
    proposals_.row(env * j_count + j) = candidates_.row(2 + j);
  }
  for (int m = 0; m < m_count; ++m) {
    for (int d = 0; d < k; ++d) {
      const auto a = static_cast<float>(config_.random_action_std * nn::StandardNormal(rng));
      candidates_(2 + j_count + m, d) = std::clamp(a, -1.0f, 1.0f);
    }
  }

  evaluator_.SetSamples(net_, net_.features().middleRows(env * t_count, t_count), rng);
  // Eq. 10: R = (1/T) sum_t R_t(. | s, a_hat_t).
  expected_.resize(2, bins);
  expected_.row(0) = evaluator_.EvaluatePaired(net_, actions).colwise().mean();
  const ConstMatrixMap probs = evaluator_.EvaluateAll(net_, candidates_);
  // Eq. 11: E = (1/M) sum_m R(. | s, a_m) = mean over the M * T rows of the random actions.
  expected_.row(1) = probs.bottomRows(static_cast<Index>(m_count) * t_count).colwise().mean();
  out.u_reward = static_cast<float>(KlDivergence(&expected_(1, 0), &expected_(0, 0), bins));

  scores_.resize(static_cast<size_t>(2 + j_count));
  advantages_.resize(static_cast<size_t>(2 + j_count));
  Scores(probs, 2 + j_count, scores_.data(), advantages_.data());
  out.policy_score = scores_[0];
  out.mean_score = scores_[1];
  out.mean_advantage = advantages_[1];
  std::copy(scores_.begin() + 2, scores_.end(),
            proposal_scores_.begin() + static_cast<long>(env * j_count));
  std::copy(advantages_.begin() + 2, advantages_.end(),
            proposal_advantages_.begin() + static_cast<long>(env * j_count));
}

namespace {

// Row e of each layer's mask for one MLP, drawn as Mlp::Forward draws them (the layer's learned
// rate under concrete dropout, else its fixed rate), so one seed always gives the same omega.
void SampleMaskRows(const nn::Mlp& mlp, int rows, int row, nn::Rng& rng,
                    std::vector<nn::Matrix>* masks) {
  masks->resize(static_cast<size_t>(mlp.num_layers()));
  for (int l = 0; l < mlp.num_layers(); ++l) {
    nn::Matrix& m = (*masks)[static_cast<size_t>(l)];
    if (m.rows() != rows || m.cols() != mlp.layer(l).in_features()) {
      m.resize(rows, mlp.layer(l).in_features());
    }
    auto r = m.middleRows(row, 1);
    if (mlp.config().concrete_dropout) {
      nn::SampleConcreteMask(mlp.dropout_rate(l), mlp.config().concrete_temperature, rng, r);
    } else if (mlp.config().dropout > 0.0f) {
      nn::SampleDropoutMask(mlp.config().dropout, rng, r);
    } else {
      r.setOnes();
    }
  }
}

}  // namespace

void UncertaintyEstimator::ThompsonSample(const float* state, const float* prev_action,
                                          const float* policy_action, int n,
                                          const uint64_t* seeds) {
  const int sd = net_.config().state_dim, k = net_.action_dim(), j_count = config_.proposals;
  thompson_x_.resize(n, sd + k);
  for (int e = 0; e < n; ++e) {
    std::copy(state + e * sd, state + (e + 1) * sd, &thompson_x_(e, 0));
    std::copy(prev_action + e * k, prev_action + (e + 1) * k, &thompson_x_(e, sd));
    nn::Rng omega(seeds[e]);  // the same draws, in the same order, at every step
    SampleMaskRows(net_.trunk(), n, e, omega, &trunk_masks_);
    SampleMaskRows(net_.action_head(), n, e, omega, &head_masks_);
    SampleMaskRows(net_.return_head(), n, e, omega, &return_masks_);
  }
  net_.ForwardPolicyWithMasks(thompson_x_, trunk_masks_, head_masks_);
  thompson_action_ = net_.action();  // a_omega, n x k
  thompson_policy_ = ConstMatrixMap(policy_action, n, k);
  // Row e of the evaluator is env e's own omega: the paired pass scores candidate e under it.
  thompson_evaluator_.SetSamplesWithMasks(net_, net_.features(), return_masks_);
  thompson_q_.resize(static_cast<size_t>(n));
  const ConstMatrixMap own = thompson_evaluator_.EvaluatePaired(net_, thompson_action_);
  for (int e = 0; e < n; ++e)
    thompson_q_[static_cast<size_t>(e)] = net_.support().Expectation(own.row(e).data());
  const ConstMatrixMap pi = thompson_evaluator_.EvaluatePaired(net_, thompson_policy_);
  for (int e = 0; e < n; ++e) {
    const float q_pi = net_.support().Expectation(pi.row(e).data());
    proposals_.row(e * j_count) = thompson_action_.row(e);
    float* adv = &proposal_advantages_[static_cast<size_t>(e * j_count)];
    adv[0] = thompson_q_[static_cast<size_t>(e)] - q_pi;
    std::fill(adv + 1, adv + j_count, -std::numeric_limits<float>::infinity());
  }
}

void UncertaintyEstimator::Scores(const ConstMatrixRef& probs, int count, float* f, float* g) {
  const int t_count = config_.mc_samples;
  const float kappa = config_.upper_bound ? -config_.kappa : config_.kappa;
  sample_returns_.resize(1, t_count);
  policy_returns_.resize(static_cast<size_t>(t_count));
  for (int c = 0; c < count; ++c) {
    for (int t = 0; t < t_count; ++t) {
      sample_returns_(0, t) = net_.support().Expectation(probs.row(c * t_count + t).data());
    }
    const float mean = sample_returns_.mean();
    const float var = (sample_returns_.array() - mean).square().mean();
    f[c] = mean - kappa * std::sqrt(var);  // f(a)
    if (c == 0) {
      std::copy(sample_returns_.data(), sample_returns_.data() + t_count, policy_returns_.begin());
      g[0] = 0.0f;
      continue;
    }
    // g(a): the same statistic on the paired differences d_t = Q_t(a) - Q_t(a_pi).
    double d_mean = 0.0, d_sq = 0.0;
    for (int t = 0; t < t_count; ++t) {
      const double d = double{sample_returns_(0, t)} - policy_returns_[static_cast<size_t>(t)];
      d_mean += d;
      d_sq += d * d;
    }
    d_mean /= t_count;
    const double d_var = std::max(0.0, d_sq / t_count - d_mean * d_mean);
    g[c] = static_cast<float>(d_mean - kappa * std::sqrt(d_var));
  }
}

}  // namespace bdrl::uncertainty
