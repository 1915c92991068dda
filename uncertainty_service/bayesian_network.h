// The Bayesian network B_phi of the paper (docs/method.md, "The network"): MC-dropout MLPs.
//
//   x = [s, a_prev]  -> trunk (ReLU, dropout p before every weight layer) -> h
//   h                -> action head (dropout, Linear) -> [f_mu | log sigma^2]
//                       a_hat = tanh(f_mu / delta)            (Eq. 6)
//                       log sigma^2 clamped to [-10, 2]       (Kendall & Gal)
//   [h, a]           -> return head (dropout, Linear, ReLU, dropout, Linear) -> logits over n
//                       bins: R(. | s, a)
//
// Dropout stays on at inference: one forward pass with T-row masks is T samples omega_t.
#pragma once

#include <cstdint>
#include <vector>

#include "common/nn/mlp.h"
#include "common/nn/rng.h"
#include "common/nn/tensor.h"
#include "uncertainty_service/return_distribution.h"

namespace bdrl::uncertainty {

struct BayesianNetworkConfig {
  int state_dim = 28;                    // normalised [observation, desired_goal]: 13 or 28
  int action_dim = 4;                    // k
  std::vector<int> hidden = {256, 256};  // trunk hidden sizes
  int return_hidden = 64;                // hidden units of the return head
  float dropout = 0.1f;                  // p, before every weight layer, also at inference
  // Learn the trunk's and the action head's rates (concrete dropout, Gal, Hron & Kendall 2017;
  // docs/method.md): p, and with it U_model, then shrinks as the data grows. Off: fixed p.
  bool concrete_dropout = true;
  float delta = 1.0f;          // Eq. 6 temperature ("inherent noise")
  int num_bins = 51;           // n
  float gamma = 0.98f;         // support [-1/(1-gamma), 0]
  float log_var_min = -10.0f;  // aleatoric head clamp
  float log_var_max = 2.0f;
};

class BayesianNetwork {
 public:
  /// Initialises the weights (PyTorch default) from `seed`.
  /// @throws std::invalid_argument on a bad config.
  BayesianNetwork(const BayesianNetworkConfig& config, uint64_t seed);

  const BayesianNetworkConfig& config() const { return config_; }
  int input_dim() const { return config_.state_dim + config_.action_dim; }
  int action_dim() const { return config_.action_dim; }
  int feature_dim() const { return config_.hidden.back(); }
  const ReturnSupport& support() const { return support_; }

  /// Trunk + action head on rows x = [s, a_prev] with fresh masks from rng.
  void ForwardPolicy(const nn::ConstMatrixRef& x, nn::Rng& rng);
  /// The same with caller masks: trunk_masks per trunk layer, head_mask for the action head.
  void ForwardPolicyWithMasks(const nn::ConstMatrixRef& x,
                              const std::vector<nn::Matrix>& trunk_masks,
                              const std::vector<nn::Matrix>& head_masks);

  // Results of the last ForwardPolicy (rows x ...).
  nn::ConstMatrixMap features() const { return trunk_.output(); }  // h
  nn::ConstMatrixMap action() const;                               // a_hat, Eq. 6
  nn::ConstMatrixMap log_var() const;                              // clamped log sigma^2
  nn::ConstMatrixMap raw_head() const { return action_head_.output(); }

  nn::Mlp& trunk() { return trunk_; }
  nn::Mlp& action_head() { return action_head_; }
  const nn::Mlp& trunk() const { return trunk_; }
  const nn::Mlp& action_head() const { return action_head_; }
  nn::Mlp& return_head() { return return_head_; }
  const nn::Mlp& return_head() const { return return_head_; }

  std::vector<nn::Parameter> parameters();

 private:
  void FinishPolicy();

  BayesianNetworkConfig config_;
  ReturnSupport support_;
  nn::Mlp trunk_, action_head_, return_head_;
  nn::Workspace action_, log_var_;
  nn::Index rows_ = 0;
};

/// Return distributions R_t(. | s, a) of candidate actions under the T dropout samples of one
/// state. The return head's first layer splits as h W_h + a W_a, so h W_h is computed once per
/// sample and each candidate costs a k x H product. Masks are drawn once per sample t and shared
/// by every candidate (one weight sample omega_t).
class ReturnHeadEvaluator {
 public:
  /// features: (T x H) trunk outputs of the T samples; draws the head's masks from rng.
  void SetSamples(const BayesianNetwork& net, const nn::ConstMatrixRef& features, nn::Rng& rng);
  /// As SetSamples with caller masks: masks[l] is (T x layer input size) of head layer l.
  void SetSamplesWithMasks(const BayesianNetwork& net, const nn::ConstMatrixRef& features,
                           const std::vector<nn::Matrix>& masks);

  /// Every candidate (C x k) under every sample: probabilities (C*T x n), row c*T + t.
  nn::ConstMatrixMap EvaluateAll(const BayesianNetwork& net, const nn::ConstMatrixRef& candidates);
  /// Candidate t under sample t only (T x k) -> (T x n): R_t(. | s, a_hat_t).
  nn::ConstMatrixMap EvaluatePaired(const BayesianNetwork& net, const nn::ConstMatrixRef& actions);

  int num_samples() const { return static_cast<int>(samples_); }

 private:
  void Prepare(const BayesianNetwork& net, const nn::ConstMatrixRef& features);
  nn::ConstMatrixMap Finish(const BayesianNetwork& net, nn::Index rows);

  nn::Index samples_ = 0;
  std::vector<nn::Matrix> masks_;  // per head layer, T rows
  nn::Matrix base_;                // (T x H_r): (h .* m0_h) W_h + b0
  nn::Workspace masked_features_, masked_action_, hidden_, probs_;
  std::vector<int> row_sample_;
};

}  // namespace bdrl::uncertainty
