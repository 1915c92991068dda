#include "agent_service/td3.h"

#include <algorithm>
#include <stdexcept>

#include "agent_service/ddpg.h"
#include "common/nn/init.h"
#include "common/nn/loss.h"

namespace bdrl::agent {
void SmoothTargetActions(float noise_std, float noise_clip, nn::Rng& rng, nn::MatrixRef actions) {
  for (nn::Index i = 0; i < actions.rows(); ++i) {
    for (nn::Index k = 0; k < actions.cols(); ++k) {
      const float noise = std::clamp(noise_std * static_cast<float>(nn::StandardNormal(rng)),
                                     -noise_clip, noise_clip);
      actions(i, k) = std::clamp(actions(i, k) + noise, -1.0f, 1.0f);
    }
  }
}

Td3::Td3(int input_dim, int action_dim, Td3Config config, uint64_t seed)
    : input_dim_(input_dim),
      action_dim_(action_dim),
      config_(std::move(config)),
      rng_(seed),
      actor_(DeterministicActorConfig(input_dim, action_dim, config_.hidden)),
      critic1_(CriticConfig(input_dim, action_dim, config_.hidden)),
      critic2_(CriticConfig(input_dim, action_dim, config_.hidden)),
      actor_target_(DeterministicActorConfig(input_dim, action_dim, config_.hidden)),
      critic1_target_(CriticConfig(input_dim, action_dim, config_.hidden)),
      critic2_target_(CriticConfig(input_dim, action_dim, config_.hidden)) {
  if (input_dim < 1 || action_dim < 1) throw std::invalid_argument("Td3: empty input or action");
  if (config_.policy_delay < 1) throw std::invalid_argument("Td3: policy_delay must be >= 1");
  nn::InitPyTorchDefault(actor_, rng_);
  nn::InitPyTorchDefault(critic1_, rng_);
  nn::InitPyTorchDefault(critic2_, rng_);
  critic_params_ = JoinParameters(critic1_.parameters("critic1."), critic2_.parameters("critic2."));
  critic_target_params_ = JoinParameters(critic1_target_.parameters("critic1_target."),
                                         critic2_target_.parameters("critic2_target."));
  actor_params_ = actor_.parameters("actor.");
  actor_target_params_ = actor_target_.parameters("actor_target.");
  nn::HardUpdate(actor_target_params_, actor_params_);
  nn::HardUpdate(critic_target_params_, critic_params_);
  actor_adam_ = std::make_unique<nn::Adam>(actor_params_, nn::AdamConfig{config_.actor_lr});
  critic_adam_ = std::make_unique<nn::Adam>(critic_params_, nn::AdamConfig{config_.critic_lr});
}

void Td3::Act(const float* inputs, int n, bool explore, float* actions) {
  nn::MatrixMap a(actions, n, action_dim_);
  a = actor_.Forward(nn::ConstMatrixMap(inputs, n, input_dim_));
  if (!explore) return;
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < action_dim_; ++k) {
      const auto noise = static_cast<float>(nn::StandardNormal(rng_));
      a(i, k) = std::clamp(a(i, k) + config_.exploration_noise * noise, -1.0f, 1.0f);
    }
    if (config_.random_eps > 0.0f && nn::UniformFloat(rng_) < config_.random_eps) {
      for (int k = 0; k < action_dim_; ++k) a(i, k) = nn::Uniform(rng_, -1.0f, 1.0f);
    }
  }
}

void Td3::Update(const NormalizedBatch& batch) {
  UpdateCritics(batch);
  ++stats_.updates;
  // SB3 td3.py: the actor and the targets move when the update count is a multiple of d.
  if (stats_.updates % config_.policy_delay != 0) return;
  UpdateActor(batch);
  nn::SoftUpdate(actor_target_params_, actor_params_, config_.tau);
  nn::SoftUpdate(critic_target_params_, critic_params_, config_.tau);
}

void Td3::UpdateCritics(const NormalizedBatch& b) {
  // Eq. 14-15: smoothed target action, then the clipped double-Q target (Eq. 10).
  next_a_ = actor_target_.Forward(nn::ConstMatrixMap(b.next_inputs, b.size, input_dim_));
  SmoothTargetActions(config_.target_noise, config_.target_noise_clip, rng_, next_a_);
  ConcatInputsActions(b.next_inputs, input_dim_, next_a_.data(), action_dim_, b.size, &sa_);
  next_q_ = critic1_target_.Forward(sa_);
  next_q_ = next_q_.cwiseMin(critic2_target_.Forward(sa_));
  target_.resize(b.size, 1);
  BellmanTargets(b.rewards, next_q_.data(), b.size, config_.gamma, config_.clip_target,
                 target_.data());
  ConcatInputsActions(b.inputs, input_dim_, b.actions, action_dim_, b.size, &sa_);
  grad_q_.resize(b.size, 1);
  double loss = 0.0, mean_q = 0.0;
  for (nn::Mlp* critic : {&critic1_, &critic2_}) {
    const nn::ConstMatrixMap q = critic->Forward(sa_);
    loss += nn::MseLoss(q, target_, grad_q_);
    mean_q += q.mean();
    critic->Backward(grad_q_);
  }
  critic_adam_->Step();
  stats_.critic_loss = loss / 2.0;
  stats_.mean_q = mean_q / 2.0;
}

void Td3::UpdateActor(const NormalizedBatch& b) {
  const nn::ConstMatrixMap pi = actor_.Forward(nn::ConstMatrixMap(b.inputs, b.size, input_dim_));
  ConcatInputsActions(b.inputs, input_dim_, pi.data(), action_dim_, b.size, &sa_);
  const nn::ConstMatrixMap q = critic1_.Forward(sa_);  // actor loss uses Q_1 only
  const float l2_scale = config_.action_l2 / static_cast<float>(b.size * action_dim_);
  stats_.actor_loss = -q.mean() + l2_scale * pi.squaredNorm();
  grad_q_.setConstant(b.size, 1, -1.0f / static_cast<float>(b.size));
  critic1_.Backward(grad_q_, {false, false, true, input_dim_});
  grad_action_ = critic1_.input_grad() + 2.0f * l2_scale * pi;
  actor_.Backward(grad_action_);
  actor_adam_->Step();
}

std::vector<nn::NamedTensor> Td3::State() {
  updates_(0, 0) = static_cast<float>(stats_.updates);
  std::vector<nn::NamedTensor> state = {{"updates", &updates_}};
  auto append = [&state](std::vector<nn::NamedTensor> more) {
    state.insert(state.end(), more.begin(), more.end());
  };
  for (const auto* params :
       {&actor_params_, &critic_params_, &actor_target_params_, &critic_target_params_}) {
    append(nn::ValuesOf(*params));
  }
  append(actor_adam_->state("actor_adam."));
  append(critic_adam_->state("critic_adam."));
  return state;
}

void Td3::LoadedState() {
  stats_.updates = static_cast<int64_t>(updates_(0, 0));
  actor_adam_->LoadedState();
  critic_adam_->LoadedState();
}

}  // namespace bdrl::agent
