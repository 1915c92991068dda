#include "agent_service/algorithms/ddpg.h"

#include <stdexcept>

#include "agent_service/algorithms/actor_critic.h"
#include "common/nn/init.h"
#include "common/nn/loss.h"

namespace bdrl::agent {

Ddpg::Ddpg(int input_dim, int action_dim, DdpgConfig config, uint64_t seed)
    : input_dim_(input_dim),
      action_dim_(action_dim),
      config_(std::move(config)),
      rng_(seed),
      actor_(DeterministicActorConfig(input_dim, action_dim, config_.hidden)),
      critic_(CriticConfig(input_dim, action_dim, config_.hidden)),
      actor_target_(DeterministicActorConfig(input_dim, action_dim, config_.hidden)),
      critic_target_(CriticConfig(input_dim, action_dim, config_.hidden)) {
  if (input_dim < 1 || action_dim < 1) throw std::invalid_argument("Ddpg: empty input or action");
  if (config_.target_every < 1) throw std::invalid_argument("Ddpg: target_every must be >= 1");
  // baselines initialises with Xavier (tf.contrib.layers.xavier_initializer).
  nn::InitXavierUniform(actor_, 1.0f, rng_);
  nn::InitXavierUniform(critic_, 1.0f, rng_);
  actor_params_ = actor_.parameters("actor.");
  critic_params_ = critic_.parameters("critic.");
  actor_target_params_ = actor_target_.parameters("actor_target.");
  critic_target_params_ = critic_target_.parameters("critic_target.");
  nn::HardUpdate(actor_target_params_, actor_params_);
  nn::HardUpdate(critic_target_params_, critic_params_);
  actor_adam_ = std::make_unique<nn::Adam>(actor_params_, nn::AdamConfig{config_.actor_lr});
  critic_adam_ = std::make_unique<nn::Adam>(critic_params_, nn::AdamConfig{config_.critic_lr});
}

void Ddpg::Act(const float* inputs, int n, bool explore, float* actions) {
  nn::MatrixMap a(actions, n, action_dim_);
  a = actor_.Forward(nn::ConstMatrixMap(inputs, n, input_dim_));
  if (!explore) return;
  random_rows_.assign(static_cast<size_t>(n), 0);
  GaussianExploration(config_.noise_eps, config_.random_eps, rng_, a, random_rows_.data());
}

void Ddpg::QValues(const float* inputs, const float* actions, int n, float* q) {
  ConcatInputsActions(inputs, input_dim_, actions, action_dim_, n, &q_sa_);
  nn::MatrixMap(q, n, 1) = critic_.Forward(q_sa_);
}

void Ddpg::Update(const NormalizedBatch& batch) {
  UpdateCritic(batch);
  UpdateActor(batch);
  ++stats_.updates;
  if (stats_.updates % config_.target_every != 0) return;
  nn::SoftUpdate(actor_target_params_, actor_params_, config_.tau);
  nn::SoftUpdate(critic_target_params_, critic_params_, config_.tau);
}

void Ddpg::UpdateCritic(const NormalizedBatch& b) {
  // y = clip(r + gamma Q'(s', pi'(s'))).
  const nn::ConstMatrixMap next_a =
      actor_target_.Forward(nn::ConstMatrixMap(b.next_inputs, b.size, input_dim_));
  ConcatInputsActions(b.next_inputs, input_dim_, next_a.data(), action_dim_, b.size, &sa_);
  const nn::ConstMatrixMap next_q = critic_target_.Forward(sa_);
  target_.resize(b.size, 1);
  BellmanTargets(b.rewards, next_q.data(), b.size, config_.gamma, config_.clip_target,
                 target_.data());
  // L_Q = mean (Q(s, a) - y)^2; first-layer input grads are not needed.
  ConcatInputsActions(b.inputs, input_dim_, b.actions, action_dim_, b.size, &sa_);
  const nn::ConstMatrixMap q = critic_.Forward(sa_);
  grad_q_.resize(b.size, 1);
  stats_.critic_loss = nn::MseLoss(q, target_, grad_q_);
  stats_.mean_q = q.mean();
  critic_.Backward(grad_q_);
  critic_adam_->Step();
}

void Ddpg::UpdateActor(const NormalizedBatch& b) {
  stats_.actor_loss = DeterministicActorStep(b, input_dim_, action_dim_, config_.action_l2, actor_,
                                             critic_, *actor_adam_, &sa_, &grad_q_, &grad_action_);
}

std::vector<nn::NamedTensor> Ddpg::State() {
  return ActorCriticState(
      &stats_.updates, {},
      {&actor_params_, &critic_params_, &actor_target_params_, &critic_target_params_},
      {{actor_adam_.get(), "actor_adam."}, {critic_adam_.get(), "critic_adam."}});
}

}  // namespace bdrl::agent
