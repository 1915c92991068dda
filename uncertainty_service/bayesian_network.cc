#include "uncertainty_service/bayesian_network.h"

#include <stdexcept>
#include <string>
#include <utility>

#include "common/nn/gemm.h"
#include "common/nn/init.h"
#include "common/nn/layers.h"
#include "common/nn/loss.h"

namespace bdrl::uncertainty {
namespace {

using nn::ConstMatrixMap;
using nn::ConstMatrixRef;
using nn::Index;
using nn::Matrix;
using nn::MatrixMap;

nn::MlpConfig TrunkConfig(const BayesianNetworkConfig& c) {
  if (c.state_dim < 1 || c.action_dim < 1 || c.hidden.empty() || c.return_hidden < 1) {
    throw std::invalid_argument("BayesianNetwork: dimensions must be positive");
  }
  if (!(c.delta > 0.0f)) throw std::invalid_argument("BayesianNetwork: delta must be > 0");
  nn::MlpConfig m;
  m.layer_sizes = {c.state_dim + c.action_dim};
  m.layer_sizes.insert(m.layer_sizes.end(), c.hidden.begin(), c.hidden.end());
  m.output_activation = nn::Activation::kRelu;  // h is a hidden representation
  m.dropout = c.dropout;
  m.concrete_dropout = c.concrete_dropout;
  return m;
}

nn::MlpConfig ActionHeadConfig(const BayesianNetworkConfig& c) {
  nn::MlpConfig m;
  m.layer_sizes = {c.hidden.back(), 2 * c.action_dim};
  m.dropout = c.dropout;
  m.concrete_dropout = c.concrete_dropout;
  return m;
}

nn::MlpConfig ReturnHeadConfig(const BayesianNetworkConfig& c) {
  nn::MlpConfig m;
  m.layer_sizes = {c.hidden.back() + c.action_dim, c.return_hidden, c.num_bins};
  m.dropout = c.dropout;
  return m;
}

}  // namespace

BayesianNetwork::BayesianNetwork(const BayesianNetworkConfig& config, uint64_t seed)
    : config_(config),
      support_(ReturnSupport::ForDiscount(config.num_bins, config.gamma)),
      trunk_(TrunkConfig(config)),
      action_head_(ActionHeadConfig(config)),
      return_head_(ReturnHeadConfig(config)) {
  nn::Rng rng(seed);
  nn::InitPyTorchDefault(trunk_, rng);
  nn::InitPyTorchDefault(action_head_, rng);
  nn::InitPyTorchDefault(return_head_, rng);
}

void BayesianNetwork::ForwardPolicy(const ConstMatrixRef& x, nn::Rng& rng) {
  trunk_.Forward(x, rng);
  action_head_.Forward(trunk_.output(), rng);
  FinishPolicy();
}

void BayesianNetwork::ForwardPolicyWithMasks(const ConstMatrixRef& x,
                                             const std::vector<Matrix>& trunk_masks,
                                             const std::vector<Matrix>& head_masks) {
  trunk_.ForwardWithMasks(x, trunk_masks);
  action_head_.ForwardWithMasks(trunk_.output(), head_masks);
  FinishPolicy();
}

void BayesianNetwork::FinishPolicy() {
  const ConstMatrixMap raw = action_head_.output();
  const Index k = config_.action_dim;
  rows_ = raw.rows();
  // Eq. 6: a_hat = tanh(f_mu(x) / delta).
  action_.View(rows_, k) = (raw.leftCols(k).array() / config_.delta).tanh().matrix();
  log_var_.View(rows_, k) =
      raw.rightCols(k).cwiseMax(config_.log_var_min).cwiseMin(config_.log_var_max);
}

ConstMatrixMap BayesianNetwork::action() const {
  return std::as_const(action_).View(rows_, config_.action_dim);
}

ConstMatrixMap BayesianNetwork::log_var() const {
  return std::as_const(log_var_).View(rows_, config_.action_dim);
}

std::vector<nn::Parameter> BayesianNetwork::parameters() {
  std::vector<nn::Parameter> params = trunk_.parameters("trunk.");
  for (auto& p : action_head_.parameters("action_head.")) params.push_back(std::move(p));
  for (auto& p : return_head_.parameters("return_head.")) params.push_back(std::move(p));
  return params;
}

// ---------------------------------------------------------------------------------------------
// ReturnHeadEvaluator

void ReturnHeadEvaluator::SetSamples(const BayesianNetwork& net, const ConstMatrixRef& features,
                                     nn::Rng& rng) {
  const nn::Mlp& head = net.return_head();
  masks_.resize(static_cast<size_t>(head.num_layers()));
  for (int l = 0; l < head.num_layers(); ++l) {
    Matrix& m = masks_[static_cast<size_t>(l)];
    m.resize(features.rows(), head.layer(l).in_features());
    if (head.config().dropout > 0.0f) {
      nn::SampleDropoutMask(head.config().dropout, rng, m);
    } else {
      m.setOnes();
    }
  }
  Prepare(net, features);
}

void ReturnHeadEvaluator::SetSamplesWithMasks(const BayesianNetwork& net,
                                              const ConstMatrixRef& features,
                                              const std::vector<Matrix>& masks) {
  if (masks.size() != 2) throw std::invalid_argument("ReturnHeadEvaluator: need 2 masks");
  masks_ = masks;
  Prepare(net, features);
}

void ReturnHeadEvaluator::Prepare(const BayesianNetwork& net, const ConstMatrixRef& features) {
  const nn::Linear& l0 = net.return_head().layer(0);
  const Index h = net.feature_dim();
  if (features.cols() != h) {
    throw std::invalid_argument("ReturnHeadEvaluator: features have " +
                                std::to_string(features.cols()) + " columns, expected " +
                                std::to_string(h));
  }
  samples_ = features.rows();
  MatrixMap masked = masked_features_.View(samples_, h);
  masked = features.cwiseProduct(masks_[0].leftCols(h));
  base_.resize(samples_, l0.out_features());
  base_.rowwise() = l0.bias().row(0);
  nn::Gemm(masked, nn::Op::kNone, l0.weight().topRows(h), nn::Op::kNone, base_, 1.0f, 1.0f);
}

ConstMatrixMap ReturnHeadEvaluator::EvaluateAll(const BayesianNetwork& net,
                                                const ConstMatrixRef& candidates) {
  const Index k = net.action_dim(), c = candidates.rows();
  const Index rows = c * samples_;
  MatrixMap a = masked_action_.View(rows, k);
  row_sample_.resize(static_cast<size_t>(rows));
  for (Index i = 0; i < c; ++i) {
    for (Index t = 0; t < samples_; ++t) {
      a.row(i * samples_ + t) = candidates.row(i).cwiseProduct(masks_[0].row(t).rightCols(k));
      row_sample_[static_cast<size_t>(i * samples_ + t)] = static_cast<int>(t);
    }
  }
  return Finish(net, rows);
}

ConstMatrixMap ReturnHeadEvaluator::EvaluatePaired(const BayesianNetwork& net,
                                                   const ConstMatrixRef& actions) {
  const Index k = net.action_dim();
  if (actions.rows() != samples_) {
    throw std::invalid_argument("ReturnHeadEvaluator::EvaluatePaired: one action per sample");
  }
  MatrixMap a = masked_action_.View(samples_, k);
  a = actions.cwiseProduct(masks_[0].rightCols(k));
  row_sample_.resize(static_cast<size_t>(samples_));
  for (Index t = 0; t < samples_; ++t) row_sample_[static_cast<size_t>(t)] = static_cast<int>(t);
  return Finish(net, samples_);
}

ConstMatrixMap ReturnHeadEvaluator::Finish(const BayesianNetwork& net, Index rows) {
  const nn::Linear& l0 = net.return_head().layer(0);
  const nn::Linear& l1 = net.return_head().layer(1);
  const Index k = net.action_dim();
  MatrixMap hidden = hidden_.View(rows, l0.out_features());
  nn::Gemm(std::as_const(masked_action_).View(rows, k), nn::Op::kNone, l0.weight().bottomRows(k),
           nn::Op::kNone, hidden);
  for (Index r = 0; r < rows; ++r) {
    const auto t = static_cast<Index>(row_sample_[static_cast<size_t>(r)]);
    hidden.row(r) = (hidden.row(r) + base_.row(t)).cwiseMax(0.0f).cwiseProduct(masks_[1].row(t));
  }
  MatrixMap probs = probs_.View(rows, l1.out_features());
  probs.rowwise() = l1.bias().row(0);
  nn::Gemm(hidden, nn::Op::kNone, l1.weight(), nn::Op::kNone, probs, 1.0f, 1.0f);
  nn::LogSoftmax(probs, probs);
  probs = probs.array().exp().matrix();
  return ConstMatrixMap(probs.data(), rows, probs.cols());
}

}  // namespace bdrl::uncertainty
