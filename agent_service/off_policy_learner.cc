#include "agent_service/off_policy_learner.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "agent_service/trainer.h"
#include "common/clock.h"

namespace bdrl::agent {

OffPolicyLearner::OffPolicyLearner(const TrainerConfig& config, const VectorEnv& env,
                                   std::unique_ptr<OffPolicyAlgorithm> algorithm)
    : algorithm_(std::move(algorithm)),
      future_p_(HerFutureP(config)),
      learning_starts_(config.learning_starts),
      batch_size_(config.batch_size),
      updates_per_step_(config.updates_per_step),
      buffer_(config.buffer_size, env.spec().max_steps, env.spec().obs_dim, env.spec().goal_dim,
              env.spec().action_dim, env.reward_function()),
      bonus_weight_(config.bayes_bonus),
      bonus_episodes_(std::max(config.bayes_bonus_episodes, 1)) {
  buffer_.set_energy_priority(config.energy_priority);
  if (bonus_weight_ > 0.0) buffer_.enable_bonus();
}

std::vector<nn::NamedTensor> OffPolicyLearner::State() {
  std::vector<nn::NamedTensor> state = algorithm_->State();
  if (bonus_weight_ > 0.0) {
    state.push_back(nn::NamedTensor::Uint64("bonus.u_stats", u_stats_, 2));
  }
  return state;
}

void OffPolicyLearner::SetBonus(const EpisodeBatch& b, int i, rl::Episode* e) {
  const int steps = b.steps;
  const float* u = &b.u_model[static_cast<size_t>(i * steps)];
  double sum = 0.0, count = 0.0;
  std::memcpy(&sum, &u_stats_[0], sizeof(double));
  std::memcpy(&count, &u_stats_[1], sizeof(double));
  for (int t = 0; t < steps; ++t) {
    if (std::isfinite(u[t]) && u[t] > 0.0f) {
      sum += u[t];
      count += 1.0;
    }
  }
  std::memcpy(&u_stats_[0], &sum, sizeof(double));
  std::memcpy(&u_stats_[1], &count, sizeof(double));
  e->bonus.resize(static_cast<size_t>(steps));
  const double mean = count > 0.0 ? sum / count : 0.0;
  for (int t = 0; t < steps; ++t) {
    // b_t = min(U / mean U, 2) / 2: twice the usual uncertainty or more is the full bonus.
    const double ratio = mean > 0.0 && std::isfinite(u[t]) ? std::max(0.0, u[t] / mean) : 0.0;
    e->bonus[static_cast<size_t>(t)] = static_cast<float>(std::min(ratio, 2.0) / 2.0);
  }
}

void OffPolicyLearner::Act(const float* inputs, int n, int /*t*/, bool evaluation, float* actions) {
  algorithm_->Act(inputs, n, !evaluation, actions);
}

void OffPolicyLearner::Learn(const EpisodeBatch& b, LearnerContext& context) {
  const int od = b.obs_dim, gd = b.goal_dim, ad = b.action_dim, steps = b.steps;
  rl::Episode e;
  e.num_steps = steps;
  for (int i = 0; i < b.n; ++i) {
    const auto slice = [i](const std::vector<float>& v, int len) {
      return std::vector<float>(v.begin() + static_cast<long>(i) * len,
                                v.begin() + static_cast<long>(i + 1) * len);
    };
    e.obs = slice(b.obs, (steps + 1) * od);
    e.achieved = slice(b.achieved, (steps + 1) * gd);
    e.goal = slice(b.goal, gd);
    e.action = slice(b.action, steps * ad);
    if (buffer_.has_bonus()) SetBonus(b, i, &e);
    StoreEpisode(e, future_p_, &buffer_, context, &scratch_obs_, &scratch_goal_);
  }
  if (buffer_.has_bonus() && !b.episode.empty()) {
    // beta_e = beta_0 max(0, 1 - e / E) at the batch's first training episode.
    const double decay = 1.0 - static_cast<double>(b.episode.front()) / bonus_episodes_;
    buffer_.set_bonus_scale(static_cast<float>(bonus_weight_ * std::max(0.0, decay)));
  }
  context.obs_norm.Recompute();
  context.goal_norm.Recompute();
  if (buffer_.num_episodes() < learning_starts_) return;
  const int updates = static_cast<int>(std::lround(updates_per_step_ * b.n * steps));
  const int bs = batch_size_, in = od + gd;
  inputs_.resize(static_cast<size_t>(bs * in));
  next_inputs_.resize(static_cast<size_t>(bs * in));
  const double start = MonotonicSeconds();
  for (int u = 0; u < updates; ++u) {
    buffer_.Sample(bs, future_p_, context.rng, &sample_);
    context.NormalizeInputs(sample_.obs.data(), sample_.goal.data(), bs, inputs_.data());
    context.NormalizeInputs(sample_.next_obs.data(), sample_.goal.data(), bs, next_inputs_.data());
    NormalizedBatch batch{bs, inputs_.data(), next_inputs_.data(), sample_.action.data(),
                          sample_.reward.data()};
    algorithm_->Update(batch);
  }
  context.updates += updates;
  context.update_seconds += MonotonicSeconds() - start;
}

void OffPolicyLearner::AddDemonstration(const rl::Episode& e, LearnerContext& context) {
  StoreEpisode(e, future_p_, &buffer_, context, &scratch_obs_, &scratch_goal_);
  context.obs_norm.Recompute();
  context.goal_norm.Recompute();
}

}  // namespace bdrl::agent
