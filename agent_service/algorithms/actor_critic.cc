#include "agent_service/algorithms/actor_critic.h"

#include <algorithm>

#include "common/nn/init.h"
#include "common/nn/loss.h"

namespace bdrl::agent {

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

bool MaybeUniformAction(float eps, nn::Rng& rng, float* row, int action_dim) {
  if (eps <= 0.0f || nn::UniformFloat(rng) >= eps) return false;
  for (int k = 0; k < action_dim; ++k) row[k] = nn::Uniform(rng, -1.0f, 1.0f);
  return true;
}

void GaussianExploration(float sigma, float random_eps, nn::Rng& rng, nn::MatrixMap a,
                         uint8_t* random) {
  for (int i = 0; i < a.rows(); ++i) {
    for (int k = 0; k < a.cols(); ++k) {
      const auto noise = static_cast<float>(nn::StandardNormal(rng));
      a(i, k) = std::clamp(a(i, k) + sigma * noise, -1.0f, 1.0f);
    }
    const bool r = MaybeUniformAction(random_eps, rng, &a(i, 0), static_cast<int>(a.cols()));
    if (random != nullptr) random[i] = r ? 1 : 0;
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

TwinCritic::TwinCritic(int input_dim, int action_dim, const nn::MlpConfig& config, float lr)
    : input_dim_(input_dim),
      action_dim_(action_dim),
      q1_(config),
      q2_(config),
      q1_target_(config),
      q2_target_(config),
      params_(JoinParameters(q1_.parameters("critic1."), q2_.parameters("critic2."))),
      target_params_(JoinParameters(q1_target_.parameters("critic1_target."),
                                    q2_target_.parameters("critic2_target."))),
      adam_(params_, nn::AdamConfig{lr}) {}

void TwinCritic::Init(nn::Rng& rng) {
  nn::InitPyTorchDefault(q1_, rng);
  nn::InitPyTorchDefault(q2_, rng);
  nn::HardUpdate(target_params_, params_);
}

void TwinCritic::Min(const nn::Matrix& sa, float* q) {
  nn::MatrixMap out(q, sa.rows(), 1);
  out = q1_.Forward(sa);
  out = out.cwiseMin(q2_.Forward(sa));
}

CriticStepStats TwinCritic::Update(const NormalizedBatch& b, const float* next_actions,
                                   const float* log_prob, float alpha, float gamma, bool clip) {
  ConcatInputsActions(b.next_inputs, input_dim_, next_actions, action_dim_, b.size, &sa_);
  next_q_ = q1_target_.Forward(sa_);
  if (log_prob != nullptr) {
    next_q_ =
        next_q_.cwiseMin(q2_target_.Forward(sa_)) - alpha * nn::ConstMatrixMap(log_prob, b.size, 1);
  } else {
    next_q_ = next_q_.cwiseMin(q2_target_.Forward(sa_));
  }
  targets_.resize(b.size, 1);
  BellmanTargets(b.rewards, next_q_.data(), b.size, gamma, clip, targets_.data());
  ConcatInputsActions(b.inputs, input_dim_, b.actions, action_dim_, b.size, &sa_);
  return TwinCriticStep(sa_, targets_, q1_, q2_, adam_, &grad_q_);
}

void TwinCritic::SoftUpdate(float tau) { nn::SoftUpdate(target_params_, params_, tau); }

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

}  // namespace bdrl::agent
