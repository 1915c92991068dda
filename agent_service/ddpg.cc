#include "agent_service/ddpg.h"

#include <algorithm>
#include <stdexcept>

#include "common/nn/init.h"
#include "common/nn/loss.h"

namespace bdrl::agent {

// ---------------------------------------------------------------------------------------------
// Helpers shared by DDPG, TD3 and SAC

std::vector<int> LayerSizes(int in, const std::vector<int>& hidden, int out) {
  std::vector<int> sizes = {in};
  sizes.insert(sizes.end(), hidden.begin(), hidden.end());
  sizes.push_back(out);
  return sizes;
}

nn::MlpConfig DeterministicActorConfig(int input_dim, int action_dim,
                                       const std::vector<int>& hidden) {
  return {LayerSizes(input_dim, hidden, action_dim), nn::Activation::kRelu, nn::Activation::kTanh,
          0.0f};
}

nn::MlpConfig CriticConfig(int input_dim, int action_dim, const std::vector<int>& hidden) {
  return {LayerSizes(input_dim + action_dim, hidden, 1), nn::Activation::kRelu,
          nn::Activation::kIdentity, 0.0f};
}

std::vector<nn::Parameter> JoinParameters(std::vector<nn::Parameter> a,
                                          const std::vector<nn::Parameter>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

void BellmanTargets(const float* rewards, const float* next_q, int n, float gamma, bool clip,
                    float* targets) {
  const float lo = -1.0f / (1.0f - gamma);
  for (int i = 0; i < n; ++i) {
    const float y = rewards[i] + gamma * next_q[i];
    targets[i] = clip ? std::clamp(y, lo, 0.0f) : y;
  }
}

void MaybeUniformAction(float eps, nn::Rng& rng, float* row, int action_dim) {
  if (eps <= 0.0f || nn::UniformFloat(rng) >= eps) return;
  for (int k = 0; k < action_dim; ++k) row[k] = nn::Uniform(rng, -1.0f, 1.0f);
}

void GaussianExploration(float sigma, float random_eps, nn::Rng& rng, nn::MatrixMap a) {
  for (int i = 0; i < a.rows(); ++i) {
    for (int k = 0; k < a.cols(); ++k) {
      const auto noise = static_cast<float>(nn::StandardNormal(rng));
      a(i, k) = std::clamp(a(i, k) + sigma * noise, -1.0f, 1.0f);
    }
    MaybeUniformAction(random_eps, rng, &a(i, 0), static_cast<int>(a.cols()));
  }
}

void ConcatInputsActions(const float* inputs, int input_dim, const float* actions, int action_dim,
                         int n, nn::Matrix* sa) {
  sa->resize(n, input_dim + action_dim);
  sa->leftCols(input_dim) = nn::ConstMatrixMap(inputs, n, input_dim);
  sa->rightCols(action_dim) = nn::ConstMatrixMap(actions, n, action_dim);
}

double DeterministicActorStep(const NormalizedBatch& b, int input_dim, int action_dim,
                              float action_l2, nn::Mlp& actor, nn::Mlp& critic, nn::Adam& adam,
                              nn::Matrix* sa, nn::Matrix* grad_q, nn::Matrix* grad_action) {
  const nn::ConstMatrixMap pi = actor.Forward(nn::ConstMatrixMap(b.inputs, b.size, input_dim));
  ConcatInputsActions(b.inputs, input_dim, pi.data(), action_dim, b.size, sa);
  const nn::ConstMatrixMap q = critic.Forward(*sa);
  const float l2_scale = action_l2 / static_cast<float>(b.size * action_dim);
  const double loss = -q.mean() + l2_scale * pi.squaredNorm();
  // dL/da = -dQ/da / B through the critic (no critic weight grads) + 2 action_l2 a / (B k).
  grad_q->setConstant(b.size, 1, -1.0f / static_cast<float>(b.size));
  critic.Backward(*grad_q, {false, false, true, input_dim});
  *grad_action = critic.input_grad() + 2.0f * l2_scale * pi;
  actor.Backward(*grad_action);
  adam.Step();
  return loss;
}

CriticStepStats TwinCriticStep(const nn::Matrix& sa, const nn::Matrix& targets, nn::Mlp& critic1,
                               nn::Mlp& critic2, nn::Adam& adam, nn::Matrix* grad_q) {
  grad_q->resize(sa.rows(), 1);
  CriticStepStats stats;
  for (nn::Mlp* critic : {&critic1, &critic2}) {
    const nn::ConstMatrixMap q = critic->Forward(sa);
    stats.loss += nn::MseLoss(q, targets, *grad_q) / 2.0;
    stats.mean_q += q.mean() / 2.0;
    critic->Backward(*grad_q);
  }
  adam.Step();
  return stats;
}

std::vector<nn::NamedTensor> ActorCriticState(
    int64_t* updates, std::vector<nn::NamedTensor> extra,
    const std::vector<const std::vector<nn::Parameter>*>& params,
    const std::vector<std::pair<nn::Adam*, std::string>>& optimisers) {
  std::vector<nn::NamedTensor> state = {nn::NamedTensor::Int64("updates", updates)};
  auto append = [&state](std::vector<nn::NamedTensor> more) {
    state.insert(state.end(), more.begin(), more.end());
  };
  append(std::move(extra));
  for (const auto* p : params) append(nn::ValuesOf(*p));
  for (const auto& [adam, prefix] : optimisers) append(adam->state(prefix));
  return state;
}

// ---------------------------------------------------------------------------------------------
// Ddpg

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
  if (explore) GaussianExploration(config_.noise_eps, config_.random_eps, rng_, a);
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
