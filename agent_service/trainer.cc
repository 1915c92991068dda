#include "agent_service/trainer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "common/clock.h"
#include "common/nn/serialize.h"
#include "common/splitmix64.h"

namespace bdrl::agent {

// One lockstep episode of every env. Per-env arrays are contiguous: env i, then time.
struct Trainer::Batch {
  int n = 0, steps = 0;
  std::vector<int64_t> episode;  // episode index of each env's episode
  std::vector<float> obs;        // n x (T+1) x obs_dim
  std::vector<float> achieved;   // n x (T+1) x goal_dim
  std::vector<float> goal;       // n x goal_dim
  std::vector<float> action;     // n x T x action_dim
  std::vector<float> reward;     // n x T
  std::vector<char> success;     // n, final step
  std::vector<uint8_t> grasped;  // n, started with the object in the gripper
  // PPO: rows t * n + i, as Rollout wants them
  std::vector<float> inputs, log_prob, value;
  std::vector<float> sampled_action;  // unclipped samples: their log-probs are what PPO stored
  // Bayesian mechanism, n x T: where each executed action came from, and its uncertainties
  std::vector<int8_t> source;
  std::vector<float> u_model, u_aleatoric, u_reward;
};

namespace {
constexpr int64_t kEvalSeedOffset = int64_t{1} << 40;
}  // namespace

bool Trainer::StartsGrasped(int64_t episode) const {
  if (config_.grasp_start <= 0.0) return false;
  const uint64_t h = SplitMix64Finalize(
      static_cast<uint64_t>(config_.seed) * kSplitMix64Gamma ^
      SplitMix64Finalize(static_cast<uint64_t>(episode) + 0x5851F42D4C957F2Dull));
  return static_cast<double>(h >> 11) * 0x1.0p-53 < config_.grasp_start;
}

Trainer::Trainer(TrainerConfig config, VectorEnv& env,
                 std::unique_ptr<OffPolicyAlgorithm> off_policy,
                 std::unique_ptr<OnPolicyAlgorithm> on_policy, TrainerObserver* observer)
    : config_(std::move(config)),
      env_(env),
      spec_(env.spec()),
      off_policy_(std::move(off_policy)),
      on_policy_(std::move(on_policy)),
      observer_(observer),
      buffer_(config_.buffer_size, spec_.max_steps, spec_.obs_dim, spec_.goal_dim, spec_.action_dim,
              env.reward_function()),
      obs_norm_(spec_.obs_dim),
      goal_norm_(spec_.goal_dim),
      rng_(static_cast<uint64_t>(config_.seed) * 0x9E3779B97F4A7C15ull + 17),
      batch_(std::make_unique<Batch>()),
      start_s_(MonotonicSeconds()) {
  if ((off_policy_ == nullptr) == (on_policy_ == nullptr)) {
    throw std::invalid_argument("Trainer needs exactly one algorithm");
  }
  buffer_.set_energy_priority(config_.energy_priority);
  gate_train_ = config_.critic_gate == "all";
  gate_eval_ = gate_train_ || config_.critic_gate == "eval";
}

Trainer::~Trainer() = default;

double Trainer::elapsed_s() const { return MonotonicSeconds() - start_s_; }

void Trainer::NormalizeInputs(const float* obs, const float* goal, int n, float* inputs) const {
  const int od = spec_.obs_dim, gd = spec_.goal_dim, in = od + gd;
  for (int i = 0; i < n; ++i) {
    obs_norm_.Normalize(obs + i * od, 1, inputs + i * in);
    goal_norm_.Normalize(goal + i * gd, 1, inputs + i * in + od);
  }
}

void Trainer::RunEpisodes(bool evaluation, Batch* b) {
  const int n = spec_.num_envs, steps = spec_.max_steps;
  const int od = spec_.obs_dim, gd = spec_.goal_dim, ad = spec_.action_dim, in = od + gd;
  b->n = n;
  b->steps = steps;
  b->episode.resize(static_cast<size_t>(n));
  b->obs.resize(static_cast<size_t>(n * (steps + 1) * od));
  b->achieved.resize(static_cast<size_t>(n * (steps + 1) * gd));
  b->goal.resize(static_cast<size_t>(n * gd));
  b->action.resize(static_cast<size_t>(n * steps * ad));
  b->reward.resize(static_cast<size_t>(n * steps));
  b->success.assign(static_cast<size_t>(n), 0);
  b->source.assign(static_cast<size_t>(n * steps), rl::kSourcePolicy);
  b->u_model.assign(static_cast<size_t>(n * steps), 0.0f);
  b->u_aleatoric.assign(static_cast<size_t>(n * steps), 0.0f);
  b->u_reward.assign(static_cast<size_t>(n * steps), 0.0f);
  if (on_policy_) {
    b->inputs.resize(static_cast<size_t>(steps * n * in));
    b->log_prob.resize(static_cast<size_t>(steps * n));
    b->value.resize(static_cast<size_t>(steps * n));
    b->sampled_action.resize(static_cast<size_t>(steps * n * ad));
  }
  std::vector<int64_t> seeds(static_cast<size_t>(n));
  b->grasped.assign(static_cast<size_t>(n), 0);
  for (int i = 0; i < n; ++i) {
    b->episode[static_cast<size_t>(i)] = episodes_done_ + i;
    if (!evaluation) b->grasped[static_cast<size_t>(i)] = StartsGrasped(episodes_done_ + i);
    seeds[static_cast<size_t>(i)] = config_.seed * 1000003 + episodes_done_ + i +
                                    (evaluation ? kEvalSeedOffset + batches_ * n : 0);
  }
  const bool record =
      evaluation ? config_.record_eval
                 : config_.record_every > 0 && (episodes_done_ / n) % config_.record_every == 0;
  const double env_start = MonotonicSeconds();
  const bool any_grasped =
      std::any_of(b->grasped.begin(), b->grasped.end(), [](uint8_t g) { return g != 0; });
  env_.Reset(seeds, record, episodes_done_, any_grasped ? b->grasped : std::vector<uint8_t>{});
  const bool random = !evaluation && episodes_done_ < config_.random_episodes;
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  inputs_.resize(static_cast<size_t>(n * in));
  scratch_obs_.resize(static_cast<size_t>(n * od));
  scratch_goal_.resize(static_cast<size_t>(n * gd));
  std::vector<float> actions(static_cast<size_t>(n * ad));
  std::vector<double> actions_d(static_cast<size_t>(n * ad));
  std::vector<float> prev_action(static_cast<size_t>(n * ad), 0.0f);  // a_{t-1}, zeros at t = 0
  for (int t = 0; t <= steps; ++t) {
    for (int i = 0; i < n; ++i) {
      const size_t s = static_cast<size_t>(i * (steps + 1) + t);
      std::copy_n(env_.observation(i), od, &b->obs[s * static_cast<size_t>(od)]);
      std::copy_n(env_.achieved_goal(i), gd, &b->achieved[s * static_cast<size_t>(gd)]);
      if (t == 0) std::copy_n(env_.desired_goal(i), gd, &b->goal[static_cast<size_t>(i * gd)]);
      std::copy_n(&b->obs[s * static_cast<size_t>(od)], od,
                  &scratch_obs_[static_cast<size_t>(i * od)]);
      if (t > 0)
        b->reward[static_cast<size_t>(i * steps + t - 1)] = static_cast<float>(env_.reward(i));
      if (t == steps) b->success[static_cast<size_t>(i)] = env_.success(i);
    }
    if (t == steps) break;
    NormalizeInputs(scratch_obs_.data(), b->goal.data(), n, inputs_.data());
    if (random) {
      for (auto& a : actions) a = uniform(rng_);
    } else if (off_policy_) {
      off_policy_->Act(inputs_.data(), n, !evaluation, actions.data());
    } else {
      const size_t row = static_cast<size_t>(t * n);
      on_policy_->Act(inputs_.data(), n, !evaluation, actions.data(), &b->log_prob[row],
                      &b->value[row]);
      std::copy(inputs_.begin(), inputs_.end(), b->inputs.begin() + static_cast<long>(row * in));
      std::copy(actions.begin(), actions.end(),
                b->sampled_action.begin() + static_cast<long>(row * ad));
    }
    if (selector_ != nullptr && !random) Select(evaluation, t, b, &actions, &prev_action);
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < ad; ++k) {
        const float a = std::clamp(actions[static_cast<size_t>(i * ad + k)], -1.0f, 1.0f);
        b->action[static_cast<size_t>((i * steps + t) * ad + k)] = a;
        actions_d[static_cast<size_t>(i * ad + k)] = a;
      }
    }
    env_.Step(actions_d.data());
  }
  env_seconds_ += MonotonicSeconds() - env_start;
}

void Trainer::Select(bool evaluation, int t, Batch* b, std::vector<float>* actions,
                     std::vector<float>* prev_action) {
  const int n = b->n, ad = spec_.action_dim, in = input_dim();
  std::vector<float>& proposal = proposal_;  // scratch: Select runs every step
  proposal.resize(actions->size());
  for (size_t j = 0; j < proposal.size(); ++j) proposal[j] = std::clamp((*actions)[j], -1.0f, 1.0f);
  selector_->Select(inputs_.data(), prev_action->data(), proposal.data(), n, in, ad, evaluation,
                    episodes_done_, &selection_);
  if (off_policy_ && (evaluation ? gate_eval_ : gate_train_)) GateByCritic(proposal.data(), n);
  bool any_bayes = false;
  for (int i = 0; i < n; ++i) {
    const size_t cell = static_cast<size_t>(i * b->steps + t), e = static_cast<size_t>(i);
    b->source[cell] = selection_.source[e];
    b->u_model[cell] = selection_.u_model[e];
    b->u_aleatoric[cell] = selection_.u_aleatoric[e];
    b->u_reward[cell] = selection_.u_reward[e];
    any_bayes = any_bayes || selection_.source[e] == rl::kSourceBayes;
  }
  if (any_bayes) {
    *actions = selection_.action;
    if (on_policy_ && !evaluation) {
      // PPO learns from the executed action: its log-probability under the current policy.
      const size_t row = static_cast<size_t>(t * n);
      on_policy_->Evaluate(inputs_.data(), actions->data(), n, &b->log_prob[row], &b->value[row]);
      std::copy(actions->begin(), actions->end(),
                b->sampled_action.begin() + static_cast<long>(row * ad));
    }
  }
  for (size_t j = 0; j < actions->size(); ++j)
    (*prev_action)[j] = std::clamp((*actions)[j], -1.0f, 1.0f);
  std::vector<float>& u = step_uncertainty_;
  u.resize(static_cast<size_t>(3 * n));
  for (size_t i = 0; i < static_cast<size_t>(n); ++i) {
    u[3 * i] = selection_.u_model[i];
    u[3 * i + 1] = selection_.u_aleatoric[i];
    u[3 * i + 2] = selection_.u_reward[i];
  }
  env_.SetStepUncertainty(u.data());
}

void Trainer::GateByCritic(const float* policy_action, int n) {
  const int ad = spec_.action_dim, in = input_dim();
  const size_t rows = static_cast<size_t>(2 * n);
  // One critic pass over 2n rows: [s_i, a_pi_i] for i < n, then [s_i, executed_i].
  gate_inputs_.resize(rows * static_cast<size_t>(in));
  gate_actions_.resize(rows * static_cast<size_t>(ad));
  gate_q_.resize(rows);
  const size_t half_in = static_cast<size_t>(n * in), half_a = static_cast<size_t>(n * ad);
  std::copy_n(inputs_.begin(), half_in, gate_inputs_.begin());
  std::copy_n(inputs_.begin(), half_in, gate_inputs_.begin() + static_cast<long>(half_in));
  std::copy_n(policy_action, half_a, gate_actions_.begin());
  std::copy_n(selection_.action.begin(), half_a, gate_actions_.begin() + static_cast<long>(half_a));
  off_policy_->QValues(gate_inputs_.data(), gate_actions_.data(), 2 * n, gate_q_.data());
  for (int i = 0; i < n; ++i) {
    const size_t e = static_cast<size_t>(i);
    if (selection_.source[e] != rl::kSourceBayes ||
        gate_q_[e + static_cast<size_t>(n)] >= gate_q_[e])
      continue;
    selection_.source[e] = rl::kSourcePolicy;
    std::copy_n(policy_action + i * ad, ad, selection_.action.begin() + static_cast<long>(i * ad));
    ++gated_steps_;
  }
}

void Trainer::StoreAndTrain(const Batch& b) {
  const int od = spec_.obs_dim, gd = spec_.goal_dim, ad = spec_.action_dim, steps = b.steps;
  const double future_p = this->future_p();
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
    StoreEpisode(e);
  }
  obs_norm_.Recompute();
  goal_norm_.Recompute();
  if (buffer_.num_episodes() < config_.learning_starts) return;
  const int updates = static_cast<int>(std::lround(config_.updates_per_step * b.n * steps));
  const int bs = config_.batch_size, in = od + gd;
  inputs_.resize(static_cast<size_t>(bs * in));
  next_inputs_.resize(static_cast<size_t>(bs * in));
  const double start = MonotonicSeconds();
  for (int u = 0; u < updates; ++u) {
    buffer_.Sample(bs, future_p, rng_, &sample_);
    NormalizeInputs(sample_.obs.data(), sample_.goal.data(), bs, inputs_.data());
    NormalizeInputs(sample_.next_obs.data(), sample_.goal.data(), bs, next_inputs_.data());
    NormalizedBatch batch{bs, inputs_.data(), next_inputs_.data(), sample_.action.data(),
                          sample_.reward.data()};
    off_policy_->Update(batch);
  }
  updates_ += updates;
  update_seconds_ += MonotonicSeconds() - start;
}

void Trainer::StoreEpisode(const rl::Episode& e) {
  buffer_.Store(e);
  // Normalisers learn from a relabelled sample of the episode, before training on it.
  buffer_.RelabelledInputs(e, future_p(), rng_, &scratch_obs_, &scratch_goal_);
  obs_norm_.Update(scratch_obs_.data(), e.num_steps);
  goal_norm_.Update(scratch_goal_.data(), e.num_steps);
}

void Trainer::AddDemonstration(const rl::Episode& e) {
  StoreEpisode(e);
  obs_norm_.Recompute();
  goal_norm_.Recompute();
}

void Trainer::TrainPpo(const Batch& b) {
  const int n = b.n, steps = b.steps, od = spec_.obs_dim, gd = spec_.goal_dim;
  const int ad = spec_.action_dim, in = od + gd;
  Rollout r;
  r.num_steps = steps;
  r.num_envs = n;
  r.inputs = b.inputs;
  r.log_probs = b.log_prob;
  r.values = b.value;
  r.actions = b.sampled_action;  // the env clips; the ratio needs the sampled action (SB3)
  r.rewards.resize(static_cast<size_t>(steps * n));
  for (int t = 0; t < steps; ++t) {
    for (int i = 0; i < n; ++i) {
      r.rewards[static_cast<size_t>(t * n + i)] = b.reward[static_cast<size_t>(i * steps + t)];
    }
  }
  // V(s_T) of the truncated final state (pitfall 13), with the statistics used to act.
  for (int i = 0; i < n; ++i) {
    std::copy_n(&b.obs[static_cast<size_t>((i * (steps + 1) + steps) * od)], od,
                &scratch_obs_[static_cast<size_t>(i * od)]);
  }
  inputs_.resize(static_cast<size_t>(n * in));
  NormalizeInputs(scratch_obs_.data(), b.goal.data(), n, inputs_.data());
  r.last_values.resize(static_cast<size_t>(n));
  std::vector<float> last_logp(static_cast<size_t>(n));
  const std::vector<float> zeros(static_cast<size_t>(n * ad), 0.0f);
  on_policy_->Evaluate(inputs_.data(), zeros.data(), n, last_logp.data(), r.last_values.data());
  const double start = MonotonicSeconds();
  on_policy_->Update(r);
  update_seconds_ += MonotonicSeconds() - start;
  updates_ = on_policy_->stats().updates;
  obs_norm_.Update(b.obs.data(), n * (steps + 1));
  std::vector<float> goals;
  for (int i = 0; i < n; ++i)
    goals.insert(goals.end(), &b.goal[static_cast<size_t>(i * gd)],
                 &b.goal[static_cast<size_t>((i + 1) * gd)]);
  goal_norm_.Update(goals.data(), n);
  obs_norm_.Recompute();
  goal_norm_.Recompute();
}

void Trainer::Publish(const Batch& b, bool evaluation) {
  const int od = spec_.obs_dim, gd = spec_.goal_dim, ad = spec_.action_dim, steps = b.steps;
  for (int i = 0; i < b.n; ++i) {
    double ret = 0.0;
    for (int t = 0; t < steps; ++t) ret += b.reward[static_cast<size_t>(i * steps + t)];
    episode_summary_t s{};
    s.utime = WallMicros();
    s.run_id = config_.run_id;
    s.task = spec_.task;
    s.algorithm = config_.algorithm;
    s.bayes = config_.bayes;
    s.seed = config_.seed;
    s.episode = b.episode[static_cast<size_t>(i)];
    s.env_id = i;
    s.evaluation = evaluation;
    s.episode_return = ret;
    s.success = b.success[static_cast<size_t>(i)] != 0;
    s.length = steps;
    s.env_steps = env_steps_;
    s.wall_time_s = MonotonicSeconds() - start_s_;
    double um = 0, ua = 0, ur = 0, bayes = 0;
    for (int t = 0; t < steps; ++t) {
      const size_t cell = static_cast<size_t>(i * steps + t);
      um += b.u_model[cell] / steps;
      ua += b.u_aleatoric[cell] / steps;
      ur += b.u_reward[cell] / steps;
      bayes += (b.source[cell] == rl::kSourceBayes ? 1.0 : 0.0) / steps;
    }
    s.mean_u_model = um;
    s.mean_u_aleatoric = ua;
    s.mean_u_reward = ur;
    s.bayes_action_fraction = bayes;
    s.grasped_start = b.grasped[static_cast<size_t>(i)] != 0;
    if (!evaluation && !s.grasped_start) {
      returns_.push_back(ret);
      successes_.push_back(s.success ? 1 : 0);
    }
    if (observer_ == nullptr) continue;
    if (evaluation && !config_.eval_data) {
      observer_->OnEpisode(s, nullptr);
      continue;
    }
    episode_data_t d{};
    d.utime = s.utime;
    d.run_id = config_.run_id;
    d.episode = s.episode;
    d.env_id = i;
    d.num_steps = steps;
    d.obs_dim = od;
    d.num_states = steps + 1;
    d.action_dim = ad;
    d.observation.resize(static_cast<size_t>(steps + 1));
    d.achieved_goal.resize(static_cast<size_t>(steps + 1));
    for (int t = 0; t <= steps; ++t) {
      const size_t row = static_cast<size_t>(i * (steps + 1) + t);
      d.observation[static_cast<size_t>(t)].assign(&b.obs[row * od], &b.obs[row * od] + od);
      d.achieved_goal[static_cast<size_t>(t)].assign(&b.achieved[row * gd],
                                                     &b.achieved[row * gd] + gd);
    }
    for (int k = 0; k < 3 && k < gd; ++k)
      d.desired_goal[k] = b.goal[static_cast<size_t>(i * gd + k)];
    d.action.resize(static_cast<size_t>(steps));
    for (int t = 0; t < steps; ++t) {
      const size_t row = static_cast<size_t>(i * steps + t);
      d.action[static_cast<size_t>(t)].assign(&b.action[row * ad], &b.action[row * ad] + ad);
    }
    d.reward.assign(&b.reward[static_cast<size_t>(i * steps)],
                    &b.reward[static_cast<size_t>(i * steps)] + steps);
    const auto cells = [&](const auto& v) {
      using T = typename std::decay_t<decltype(v)>::value_type;
      return std::vector<T>(v.begin() + i * steps, v.begin() + (i + 1) * steps);
    };
    d.source = cells(b.source);
    d.u_model = cells(b.u_model);
    d.u_aleatoric = cells(b.u_aleatoric);
    d.u_reward = cells(b.u_reward);
    observer_->OnEpisode(s, &d);
  }
}

void Trainer::PublishStats() {
  if (observer_ == nullptr) return;
  const TrainStats a = off_policy_ ? off_policy_->stats() : on_policy_->stats();
  training_stats_t s{};
  s.utime = WallMicros();
  s.run_id = config_.run_id;
  s.source = "agent";
  s.algorithm = config_.algorithm;
  s.episode = episodes_done_;
  s.env_steps = env_steps_;
  s.updates = updates_;
  s.actor_loss = a.actor_loss;
  s.critic_loss = a.critic_loss;
  s.mean_q = a.mean_q;
  s.alpha = a.alpha;
  s.entropy = a.entropy;
  s.degraded_steps = selector_ ? selector_->degraded_steps() : 0;
  s.updates_per_s = update_seconds_ > 0 ? static_cast<double>(updates_) / update_seconds_ : 0.0;
  const double elapsed = MonotonicSeconds() - start_s_;
  s.env_steps_per_s = elapsed > 0 ? static_cast<double>(env_steps_) / elapsed : 0.0;
  observer_->OnTrainStats(s);
}

void Trainer::Train(int max_batches) {
  int done = 0;
  while (episodes_done_ < config_.episodes && (max_batches < 0 || done < max_batches)) {
    RunEpisodes(false, batch_.get());
    env_steps_ += static_cast<int64_t>(batch_->n) * batch_->steps;
    if (off_policy_) {
      StoreAndTrain(*batch_);
    } else {
      TrainPpo(*batch_);
    }
    Publish(*batch_, false);
    episodes_done_ += batch_->n;
    ++batches_;
    ++done;
    if (config_.stats_every > 0 && batches_ % config_.stats_every == 0) PublishStats();
    if (config_.eval_every > 0 &&
        (episodes_done_ / batch_->n) % std::max<int64_t>(1, config_.eval_every / batch_->n) == 0) {
      Evaluate(config_.eval_episodes);
    }
  }
}

evaluation_result_t Trainer::Evaluate(int n) {
  std::vector<double> returns;
  int successes = 0;
  Batch eval;
  while (static_cast<int>(returns.size()) < n) {
    RunEpisodes(true, &eval);
    Publish(eval, true);
    ++batches_;  // distinct evaluation seeds per batch
    for (int i = 0; i < eval.n && static_cast<int>(returns.size()) < n; ++i) {
      double ret = 0.0;
      for (int t = 0; t < eval.steps; ++t)
        ret += eval.reward[static_cast<size_t>(i * eval.steps + t)];
      returns.push_back(ret);
      successes += eval.success[static_cast<size_t>(i)] ? 1 : 0;
    }
  }
  double mean = 0.0, var = 0.0;
  for (double r : returns) mean += r / n;
  for (double r : returns) var += (r - mean) * (r - mean) / n;
  evaluation_result_t result{};
  result.utime = WallMicros();
  result.run_id = config_.run_id;
  result.episode = episodes_done_;
  result.env_steps = env_steps_;
  result.num_episodes = n;
  result.success_rate = static_cast<double>(successes) / n;
  result.mean_return = mean;
  result.std_return = std::sqrt(var);
  if (observer_) observer_->OnEvaluation(result);
  return result;
}

}  // namespace bdrl::agent
