#include "agent_service/algorithms/td3.h"

#include <algorithm>
#include <stdexcept>

#include "agent_service/algorithms/actor_critic.h"
#include "common/nn/init.h"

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
      actor_target_(DeterministicActorConfig(input_dim, action_dim, config_.hidden)),
      critics_(input_dim, action_dim, CriticConfig(input_dim, action_dim, config_.hidden),
               config_.critic_lr) {
  if (input_dim < 1 || action_dim < 1) throw std::invalid_argument("Td3: empty input or action");
  if (config_.policy_delay < 1) throw std::invalid_argument("Td3: policy_delay must be >= 1");
  nn::InitPyTorchDefault(actor_, rng_);
  critics_.Init(rng_);
  actor_params_ = actor_.parameters("actor.");
  actor_target_params_ = actor_target_.parameters("actor_target.");
  nn::HardUpdate(actor_target_params_, actor_params_);
  actor_adam_ = std::make_unique<nn::Adam>(actor_params_, nn::AdamConfig{config_.actor_lr});
}

void Td3::Act(const float* inputs, int n, bool explore, float* actions) {
  nn::MatrixMap a(actions, n, action_dim_);
  a = actor_.Forward(nn::ConstMatrixMap(inputs, n, input_dim_));
  if (!explore) return;
  random_rows_.assign(static_cast<size_t>(n), 0);
  GaussianExploration(config_.exploration_noise, config_.random_eps, rng_, a, random_rows_.data());
}

void Td3::QValues(const float* inputs, const float* actions, int n, float* q) {
  ConcatInputsActions(inputs, input_dim_, actions, action_dim_, n, &q_sa_);
  critics_.Min(q_sa_, q);
}

void Td3::Update(const NormalizedBatch& batch) {
  UpdateCritics(batch);
  ++stats_.updates;
  // SB3 td3.py: the actor and the targets move when the update count is a multiple of d.
  if (stats_.updates % config_.policy_delay != 0) return;
  UpdateActor(batch);
  nn::SoftUpdate(actor_target_params_, actor_params_, config_.tau);
  critics_.SoftUpdate(config_.tau);
}

void Td3::UpdateCritics(const NormalizedBatch& b) {
  // Eq. 14-15: smoothed target action, then the clipped double-Q target (Eq. 10).
  next_a_ = actor_target_.Forward(nn::ConstMatrixMap(b.next_inputs, b.size, input_dim_));
  SmoothTargetActions(config_.target_noise, config_.target_noise_clip, rng_, next_a_);
  const CriticStepStats c =
      critics_.Update(b, next_a_.data(), nullptr, 0.0f, config_.gamma, config_.clip_target);
  stats_.critic_loss = c.loss;
  stats_.mean_q = c.mean_q;
}

void Td3::UpdateActor(const NormalizedBatch& b) {
  // The actor loss uses Q_1 only (Fujimoto et al. 2018, Alg. 1).
  stats_.actor_loss =
      DeterministicActorStep(b, input_dim_, action_dim_, config_.action_l2, actor_, critics_.q1(),
                             *actor_adam_, &sa_, &grad_q_, &grad_action_);
}

std::vector<nn::NamedTensor> Td3::State() {
  return ActorCriticState(
      &stats_.updates, {},
      {&actor_params_, &critics_.params(), &actor_target_params_, &critics_.target_params()},
      {{actor_adam_.get(), "actor_adam."}, {&critics_.adam(), "critic_adam."}});
}

}  // namespace bdrl::agent
