#include "agent_service/ppo_learner.h"

#include <algorithm>

#include "rl/action_selector.h"

#include "agent_service/trainer.h"
#include "common/clock.h"

namespace bdrl::agent {

PpoLearner::PpoLearner(const TrainerConfig& config, const VectorEnv& env,
                       std::unique_ptr<OnPolicyAlgorithm> algorithm)
    : algorithm_(std::move(algorithm)),
      input_dim_(env.spec().obs_dim + env.spec().goal_dim),
      action_dim_(env.spec().action_dim),
      future_p_(HerFutureP(config)),
      replay_(config.buffer_size, env.spec().max_steps, env.spec().obs_dim, env.spec().goal_dim,
              env.spec().action_dim, env.reward_function()) {
  replay_.set_energy_priority(config.energy_priority);
  const size_t rows = static_cast<size_t>(env.spec().max_steps * env.spec().num_envs);
  inputs_.resize(rows * static_cast<size_t>(input_dim_));
  log_prob_.resize(rows);
  value_.resize(rows);
  sampled_action_.resize(rows * static_cast<size_t>(action_dim_));
  foreign_.assign(rows, 0);
}

void PpoLearner::Act(const float* inputs, int n, int t, bool evaluation, float* actions) {
  if (evaluation) {
    eval_log_prob_.resize(static_cast<size_t>(n));
    eval_value_.resize(static_cast<size_t>(n));
    algorithm_->Act(inputs, n, false, actions, eval_log_prob_.data(), eval_value_.data());
    return;
  }
  const size_t row = static_cast<size_t>(t * n);
  algorithm_->Act(inputs, n, true, actions, &log_prob_[row], &value_[row]);
  std::copy_n(inputs, n * input_dim_, inputs_.begin() + static_cast<long>(row * input_dim_));
  std::copy_n(actions, n * action_dim_,
              sampled_action_.begin() + static_cast<long>(row * action_dim_));
  std::fill_n(&foreign_[row], n, uint8_t{0});
}

void PpoLearner::ActionsReplaced(const float* inputs, const float* actions, const int8_t* source,
                                 int n, int t, bool evaluation) {
  if (evaluation) return;
  replaced_logp_.resize(static_cast<size_t>(n));
  replaced_value_.resize(static_cast<size_t>(n));
  algorithm_->Evaluate(inputs, actions, n, replaced_logp_.data(), replaced_value_.data());
  for (int i = 0; i < n; ++i) {
    if (source[i] != rl::kSourceBayes) continue;
    const size_t row = static_cast<size_t>(t * n + i), e = static_cast<size_t>(i);
    log_prob_[row] = replaced_logp_[e];
    value_[row] = replaced_value_[e];
    foreign_[row] = 1;
    std::copy_n(actions + i * action_dim_, action_dim_,
                &sampled_action_[row * static_cast<size_t>(action_dim_)]);
  }
}

void PpoLearner::Learn(const EpisodeBatch& b, LearnerContext& context) {
  const int n = b.n, steps = b.steps, od = b.obs_dim, gd = b.goal_dim, ad = b.action_dim;
  const int batches = algorithm_->rollout_batches(), envs = batches * n, k = pending_;
  Rollout& r = rollout_;
  if (k == 0) {
    r.num_steps = steps;
    r.num_envs = envs;
    const size_t rows = static_cast<size_t>(steps * envs);
    r.inputs.resize(rows * static_cast<size_t>(input_dim_));
    r.log_probs.resize(rows);
    r.values.resize(rows);
    r.actions.resize(rows * static_cast<size_t>(ad));  // the sampled actions (SB3: the env clips)
    r.rewards.resize(rows);
    r.last_values.resize(static_cast<size_t>(envs));
    r.foreign.assign(rows, 0);
  }
  // This batch's rows t * n + i become rollout rows t * envs + k n + i.
  for (int t = 0; t < steps; ++t) {
    for (int i = 0; i < n; ++i) {
      const size_t src = static_cast<size_t>(t * n + i),
                   dst = static_cast<size_t>(t * envs + k * n + i);
      std::copy_n(&inputs_[src * static_cast<size_t>(input_dim_)], input_dim_,
                  &r.inputs[dst * static_cast<size_t>(input_dim_)]);
      std::copy_n(&sampled_action_[src * static_cast<size_t>(ad)], ad,
                  &r.actions[dst * static_cast<size_t>(ad)]);
      r.log_probs[dst] = log_prob_[src];
      r.values[dst] = value_[src];
      r.rewards[dst] = b.reward[static_cast<size_t>(i * steps + t)];
      r.foreign[dst] = foreign_[src];
    }
  }
  // V(s_T) of the final state, which the time limit truncated, with the statistics used to act.
  scratch_obs_.resize(static_cast<size_t>(n * od));
  for (int i = 0; i < n; ++i) {
    std::copy_n(&b.obs[static_cast<size_t>((i * (steps + 1) + steps) * od)], od,
                &scratch_obs_[static_cast<size_t>(i * od)]);
  }
  last_inputs_.resize(static_cast<size_t>(n * (od + gd)));
  context.NormalizeInputs(scratch_obs_.data(), b.goal.data(), n, last_inputs_.data());
  last_logp_.resize(static_cast<size_t>(n));
  zeros_.assign(static_cast<size_t>(n * ad), 0.0f);
  algorithm_->Evaluate(last_inputs_.data(), zeros_.data(), n, last_logp_.data(),
                       &r.last_values[static_cast<size_t>(k * n)]);
  if (++pending_ == batches) {
    pending_ = 0;
    const double start = MonotonicSeconds();
    algorithm_->Update(r);
    context.update_seconds += MonotonicSeconds() - start;
    context.updates = algorithm_->stats().updates;
  }
  context.obs_norm.Update(b.obs.data(), n * (steps + 1));
  std::vector<float> goals;
  for (int i = 0; i < n; ++i)
    goals.insert(goals.end(), &b.goal[static_cast<size_t>(i * gd)],
                 &b.goal[static_cast<size_t>((i + 1) * gd)]);
  context.goal_norm.Update(goals.data(), n);
  context.obs_norm.Recompute();
  context.goal_norm.Recompute();
}

void PpoLearner::AddDemonstration(const rl::Episode& e, LearnerContext& context) {
  StoreEpisode(e, future_p_, &replay_, context, &scratch_obs_, &scratch_goal_);
  context.obs_norm.Recompute();
  context.goal_norm.Recompute();
}

}  // namespace bdrl::agent
