// TQC (Kuznetsov et al. 2020, arXiv 2005.04269, as sb3_contrib tqc.py): SAC (sac.h) whose
// critics each output M quantiles theta_j1..theta_jM of the return at (s, a); the target drops
// the d largest quantiles per critic from the pooled mixture:
//   a' ~ pi(.|s'),  z_(1) <= .. <= z_(2M)  the sorted {theta'_jm(s', a')}       (Eq. 11)
//   y_i = clip(r + gamma (z_(i) - alpha log pi(a'|s')), -1/(1-gamma), 0),
//         i = 1..K, K = 2 (M - d)
//   L_Z  = sum_j 1/(B M K) sum_{b,m,i} |tau_m - 1{u < 0}| H(u),  u = y_i - theta_jm(s, a),
//          tau_m = (m + 0.5) / M, H the Huber loss with kappa = 1 (nn::QuantileHuberLoss)
//   L_pi = mean (alpha log pi(a~|s) - 1/(2M) sum_{j,m} theta_jm(s, a~))
// The clip keeps targets in the range of returns of rewards in [-1, 0]. The actor, L_alpha and
// the targets' Polyak moves are SAC's. Configured by SacConfig (sac.* keys): sac.quantiles = M
// > 0 selects TQC, sac.drop_per_net = d.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "agent_service/algorithms/algorithm.h"
#include "agent_service/algorithms/sac.h"
#include "common/nn/tensor.h"

namespace bdrl::agent {

// TQC's truncated targets (Eq. 11): per row b the keep smallest of the 2M pooled target
// quantiles [z1(b, :), z2(b, :)] in ascending order, as r_b + gamma (z - alpha log_prob_b),
// clipped to [-1/(1-gamma), 0] when clip. z1 and z2 are (B x M); targets becomes (B x keep).
// Allocation-free once targets has that size.
void TruncatedQuantileTargets(const float* rewards, const nn::ConstMatrixRef& z1,
                              const nn::ConstMatrixRef& z2, const float* log_prob, float alpha,
                              float gamma, int keep, bool clip, nn::Matrix* targets);

class Tqc final : public Sac {
 public:
  // @throws std::invalid_argument as Sac (but for quantiles), on quantiles < 1, or on
  // drop_per_net outside [0, quantiles).
  Tqc(int input_dim, int action_dim, SacConfig config, uint64_t seed);

  std::string name() const override { return "tqc"; }
  // The mean of all 2M quantiles, as the actor's objective reads them.
  void QValues(const float* inputs, const float* actions, int n, float* q) override;

 private:
  void UpdateCritics(const NormalizedBatch& batch, float alpha) override;
  void CriticActionGrad(const NormalizedBatch& batch, float alpha) override;
};

// The algorithm of the sac.* keys: Tqc when config.quantiles > 0, else Sac.
std::unique_ptr<OffPolicyAlgorithm> MakeSacOrTqc(int input_dim, int action_dim,
                                                 const SacConfig& config, uint64_t seed);

}  // namespace bdrl::agent
