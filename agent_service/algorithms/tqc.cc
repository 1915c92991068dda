#include "agent_service/algorithms/tqc.h"

#include <algorithm>
#include <stdexcept>

#include "agent_service/algorithms/actor_critic.h"
#include "common/nn/loss.h"

namespace bdrl::agent {

void TruncatedQuantileTargets(const float* rewards, const nn::ConstMatrixRef& z1,
                              const nn::ConstMatrixRef& z2, const float* log_prob, float alpha,
                              float gamma, int keep, bool clip, nn::Matrix* targets) {
  const nn::Index n = z1.rows(), m = z1.cols();
  if (z2.rows() != n || z2.cols() != m || keep < 1 || keep > 2 * m) {
    throw std::invalid_argument("TruncatedQuantileTargets: shapes or keep out of range");
  }
  targets->resize(n, keep);
  const float lo = -1.0f / (1.0f - gamma);  // as BellmanTargets
  for (nn::Index b = 0; b < n; ++b) {
    // The keep smallest pooled quantiles: a max-heap of the smallest seen so far in the row.
    float* row = &(*targets)(b, 0);
    int size = 0;
    const auto offer = [&](float z) {
      if (size < keep) {
        row[size++] = z;
        std::push_heap(row, row + size);
      } else if (z < row[0]) {
        std::pop_heap(row, row + keep);
        row[keep - 1] = z;
        std::push_heap(row, row + keep);
      }
    };
    for (nn::Index j = 0; j < m; ++j) offer(z1(b, j));
    for (nn::Index j = 0; j < m; ++j) offer(z2(b, j));
    std::sort_heap(row, row + keep);
    for (int i = 0; i < keep; ++i) {
      const float y = rewards[b] + gamma * (row[i] - alpha * log_prob[b]);
      row[i] = clip ? std::clamp(y, lo, 0.0f) : y;
    }
  }
}

Tqc::Tqc(int input_dim, int action_dim, SacConfig config, uint64_t seed)
    : Sac(input_dim, action_dim, config, seed, std::max(1, config.quantiles)) {
  if (config_.quantiles < 1) throw std::invalid_argument("Tqc: quantiles must be >= 1");
  if (config_.drop_per_net < 0 || config_.drop_per_net >= config_.quantiles) {
    throw std::invalid_argument("Tqc: drop_per_net must be in [0, quantiles)");
  }
}

void Tqc::QValues(const float* inputs, const float* actions, int n, float* q) {
  ConcatInputsActions(inputs, input_dim_, actions, action_dim_, n, &q_sa_);
  nn::MatrixMap out(q, n, 1);
  q_out_ = critics_.q1().Forward(q_sa_).rowwise().mean();
  out = 0.5f * (q_out_ + critics_.q2().Forward(q_sa_).rowwise().mean());
}

void Tqc::UpdateCritics(const NormalizedBatch& b, float alpha) {
  // Truncated mixture of the target critics at a' ~ pi(.|s') (Eq. 11).
  SamplePolicy(b.next_inputs, b.size, &next_policy_);
  ConcatInputsActions(b.next_inputs, input_dim_, next_policy_.action().data(), action_dim_, b.size,
                      &sa_);
  const nn::ConstMatrixMap z1 = critics_.q1_target().Forward(sa_);
  const nn::ConstMatrixMap z2 = critics_.q2_target().Forward(sa_);
  const int keep = 2 * (config_.quantiles - config_.drop_per_net);
  TruncatedQuantileTargets(b.rewards, z1, z2, next_policy_.log_prob().data(), alpha, config_.gamma,
                           keep, config_.clip_target, &target_);
  // Quantile Huber loss of each critic's M quantiles against all K targets; one Adam over both.
  ConcatInputsActions(b.inputs, input_dim_, b.actions, action_dim_, b.size, &sa_);
  grad_q_.resize(b.size, config_.quantiles);
  stats_.critic_loss = 0.0;
  stats_.mean_q = 0.0;
  for (nn::Mlp* critic : {&critics_.q1(), &critics_.q2()}) {
    const nn::ConstMatrixMap z = critic->Forward(sa_);
    stats_.critic_loss += nn::QuantileHuberLoss(z, target_, 1.0f, grad_q_) / 2.0;
    stats_.mean_q += z.mean() / 2.0;
    critic->Backward(grad_q_);
  }
  critics_.adam().Step();
}

void Tqc::CriticActionGrad(const NormalizedBatch& b, float alpha) {
  // L_pi = mean_b (alpha log pi - mean of the 2M quantiles): dL/dtheta_jm = -1/(2 B M) for
  // every quantile of both critics, backpropagated to the action only.
  const nn::ConstMatrixMap z1 = critics_.q1().Forward(sa_);
  const nn::ConstMatrixMap z2 = critics_.q2().Forward(sa_);
  const float inv_n = 1.0f / static_cast<float>(2 * b.size * config_.quantiles);
  stats_.actor_loss = alpha * policy_.log_prob().mean() - (z1.sum() + z2.sum()) * inv_n;
  const nn::BackwardOptions to_action{false, false, true, input_dim_};
  grad_q_.setConstant(b.size, config_.quantiles, -inv_n);
  critics_.q1().Backward(grad_q_, to_action);
  grad_action_ = critics_.q1().input_grad();
  critics_.q2().Backward(grad_q_, to_action);
  grad_action_ += critics_.q2().input_grad();
}

std::unique_ptr<OffPolicyAlgorithm> MakeSacOrTqc(int input_dim, int action_dim,
                                                 const SacConfig& config, uint64_t seed) {
  if (config.quantiles > 0) return std::make_unique<Tqc>(input_dim, action_dim, config, seed);
  return std::make_unique<Sac>(input_dim, action_dim, config, seed);
}

}  // namespace bdrl::agent
