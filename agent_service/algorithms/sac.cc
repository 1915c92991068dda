#include "agent_service/algorithms/sac.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "agent_service/algorithms/actor_critic.h"
#include "common/nn/init.h"

namespace bdrl::agent {
namespace {

// Gaussian actor [o, g] -> [mu, raw log_std] (one linear head for both, as SB3's two heads).
nn::MlpConfig GaussianActorConfig(int input_dim, int action_dim, const std::vector<int>& hidden) {
  return {LayerSizes(input_dim, hidden, 2 * action_dim), nn::Activation::kRelu,
          nn::Activation::kIdentity, 0.0f};
}

// [o, g, a] -> Q, or -> M quantiles with TQC critics.
nn::MlpConfig SacCriticConfig(int input_dim, int action_dim, const std::vector<int>& hidden,
                              int outputs) {
  nn::MlpConfig c = CriticConfig(input_dim, action_dim, hidden);
  c.layer_sizes.back() = outputs;
  return c;
}

}  // namespace

Sac::Sac(int input_dim, int action_dim, SacConfig config, uint64_t seed)
    : Sac(input_dim, action_dim, std::move(config), seed, 1) {
  if (config_.quantiles != 0) {
    throw std::invalid_argument("Sac: quantiles must be 0 (quantile critics are Tqc's)");
  }
}

Sac::Sac(int input_dim, int action_dim, SacConfig config, uint64_t seed, int critic_outputs)
    : input_dim_(input_dim),
      action_dim_(action_dim),
      config_(std::move(config)),
      target_entropy_(config_.target_entropy != 0.0f ? config_.target_entropy
                                                     : -static_cast<float>(action_dim)),
      rng_(seed),
      actor_(GaussianActorConfig(input_dim, action_dim, config_.hidden)),
      critics_(input_dim, action_dim,
               SacCriticConfig(input_dim, action_dim, config_.hidden, critic_outputs),
               config_.critic_lr),
      policy_(config_.log_std_min, config_.log_std_max),
      next_policy_(config_.log_std_min, config_.log_std_max) {
  if (input_dim < 1 || action_dim < 1) throw std::invalid_argument("Sac: empty input or action");
  if (!(config_.initial_alpha > 0.0f)) throw std::invalid_argument("Sac: initial_alpha <= 0");
  if (config_.target_every < 1) throw std::invalid_argument("Sac: target_every must be >= 1");
  nn::InitPyTorchDefault(actor_, rng_);
  critics_.Init(rng_);
  log_alpha_(0, 0) = std::log(config_.initial_alpha);
  actor_adam_ =
      std::make_unique<nn::Adam>(actor_.parameters("actor."), nn::AdamConfig{config_.actor_lr});
  alpha_adam_ = std::make_unique<nn::Adam>(
      std::vector<nn::Parameter>{{"log_alpha", &log_alpha_, &log_alpha_grad_}},
      nn::AdamConfig{config_.alpha_lr});
}

float Sac::alpha() const { return std::exp(log_alpha_(0, 0)); }

void Sac::SamplePolicy(const float* inputs, int n, nn::TanhGaussian* policy) {
  const nn::ConstMatrixMap out = actor_.Forward(nn::ConstMatrixMap(inputs, n, input_dim_));
  policy->Sample(out.leftCols(action_dim_), out.rightCols(action_dim_), rng_);
}

void Sac::Act(const float* inputs, int n, bool explore, float* actions) {
  nn::MatrixMap a(actions, n, action_dim_);
  if (explore) {
    SamplePolicy(inputs, n, &policy_);
    a = policy_.action();
    random_rows_.assign(static_cast<size_t>(n), 0);
    for (int i = 0; i < n; ++i) {
      random_rows_[static_cast<size_t>(i)] =
          MaybeUniformAction(config_.random_eps, rng_, &a(i, 0), action_dim_) ? 1 : 0;
    }
  } else {
    const nn::ConstMatrixMap out = actor_.Forward(nn::ConstMatrixMap(inputs, n, input_dim_));
    nn::TanhGaussian::MeanAction(out.leftCols(action_dim_), a);
  }
}

void Sac::Sample(const float* inputs, int n, float* actions, float* log_probs) {
  SamplePolicy(inputs, n, &policy_);
  nn::MatrixMap(actions, n, action_dim_) = policy_.action();
  nn::MatrixMap(log_probs, n, 1) = policy_.log_prob();
}

void Sac::QValues(const float* inputs, const float* actions, int n, float* q) {
  ConcatInputsActions(inputs, input_dim_, actions, action_dim_, n, &q_sa_);
  critics_.Min(q_sa_, q);
}

void Sac::Update(const NormalizedBatch& batch) {
  const float alpha = this->alpha();
  UpdateCritics(batch, alpha);
  UpdateActor(batch, alpha);
  if (config_.learn_alpha) UpdateAlpha();
  stats_.alpha = alpha;
  ++stats_.updates;
  if (stats_.updates % config_.target_every == 0) critics_.SoftUpdate(config_.tau);
}

void Sac::UpdateCritics(const NormalizedBatch& b, float alpha) {
  // Soft target with a fresh a' ~ pi(.|s') (Eq. 3 with the soft value of Eq. 3's V), then Eq. 5
  // for both critics.
  SamplePolicy(b.next_inputs, b.size, &next_policy_);
  const CriticStepStats c =
      critics_.Update(b, next_policy_.action().data(), next_policy_.log_prob().data(), alpha,
                      config_.gamma, config_.clip_target);
  stats_.critic_loss = c.loss;
  stats_.mean_q = c.mean_q;
}

void Sac::UpdateActor(const NormalizedBatch& b, float alpha) {
  SamplePolicy(b.inputs, b.size, &policy_);
  ConcatInputsActions(b.inputs, input_dim_, policy_.action().data(), action_dim_, b.size, &sa_);
  CriticActionGrad(b, alpha);
  const float inv_b = 1.0f / static_cast<float>(b.size);
  stats_.entropy = -policy_.log_prob().mean();
  // Through the reparameterised tanh-Gaussian sample to [mu, log_std] (Eq. 11).
  grad_log_prob_.setConstant(b.size, 1, alpha * inv_b);
  grad_out_.resize(b.size, 2 * action_dim_);
  policy_.Backward(grad_action_, grad_log_prob_, grad_out_.leftCols(action_dim_),
                   grad_out_.rightCols(action_dim_));
  actor_.Backward(grad_out_);
  actor_adam_->Step();
}

void Sac::CriticActionGrad(const NormalizedBatch& b, float alpha) {
  nn::Mlp& critic1 = critics_.q1();
  nn::Mlp& critic2 = critics_.q2();
  q1_ = critic1.Forward(sa_);
  const nn::ConstMatrixMap q2 = critic2.Forward(sa_);
  q_min_ = q1_.cwiseMin(q2);
  const float inv_b = 1.0f / static_cast<float>(b.size);
  stats_.actor_loss = (alpha * policy_.log_prob() - q_min_).mean();
  // Eq. 7 through the min: dL/dQ_j = -1/B on the rows where Q_j is the minimum (ties: Q_1, as
  // torch.min), backpropagated to the action only.
  const nn::BackwardOptions to_action{false, false, true, input_dim_};
  grad_q_ = (q1_.array() <= q2.array()).cast<float>() * -inv_b;
  critic1.Backward(grad_q_, to_action);
  grad_action_ = critic1.input_grad();
  grad_q_ = (q1_.array() > q2.array()).cast<float>() * -inv_b;
  critic2.Backward(grad_q_, to_action);
  grad_action_ += critic2.input_grad();
}

void Sac::UpdateAlpha() {
  // d/dlog_alpha of -mean(log_alpha (log pi + target_entropy)), log pi detached (Eq. 18).
  log_alpha_grad_(0, 0) = -(policy_.log_prob().array() + target_entropy_).mean();
  alpha_adam_->Step();
}

std::vector<nn::NamedTensor> Sac::State() {
  const std::vector<nn::Parameter> actor = actor_.parameters("actor.");
  return ActorCriticState(&stats_.updates, {{"log_alpha", &log_alpha_}},
                          {&actor, &critics_.params(), &critics_.target_params()},
                          {{actor_adam_.get(), "actor_adam."},
                           {&critics_.adam(), "critic_adam."},
                           {alpha_adam_.get(), "alpha_adam."}});
}

}  // namespace bdrl::agent
