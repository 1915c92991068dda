#include "agent_service/trainer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "agent_service/episode_messages.h"
#include "common/clock.h"
#include "common/nn/mlp.h"
#include "common/splitmix64.h"

namespace bdrl::agent {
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
    : Trainer(config, env, MakeLearner(config, env, std::move(off_policy), std::move(on_policy)),
              observer) {}

Trainer::Trainer(TrainerConfig config, VectorEnv& env, std::unique_ptr<Learner> learner,
                 TrainerObserver* observer)
    : config_(std::move(config)),
      env_(env),
      spec_(env.spec()),
      learner_(std::move(learner)),
      observer_(observer),
      router_(CriticGate::Parse(config_.critic_gate), spec_.obs_dim + spec_.goal_dim,
              spec_.action_dim),
      obs_norm_(spec_.obs_dim),
      goal_norm_(spec_.goal_dim),
      rng_(static_cast<uint64_t>(config_.seed) * kSplitMix64Gamma + 17),
      batch_(std::make_unique<EpisodeBatch>()),
      start_s_(MonotonicSeconds()) {
  if (learner_ == nullptr) throw std::invalid_argument("Trainer needs a learner");
  kept_exploration_ = config_.bayes_exploration == "kept";
  policy_exploration_ = config_.bayes_exploration == "policy";
  eval_policy_ = config_.bayes_eval == "policy";
}

Trainer::~Trainer() = default;

double Trainer::elapsed_s() const { return MonotonicSeconds() - start_s_; }

LearnerContext Trainer::context() {
  return {obs_norm_, goal_norm_, rng_, updates_, update_seconds_};
}

void Trainer::RunEpisodes(bool evaluation, EpisodeBatch* b) {
  for (int lost = 1;; ++lost) {
    try {
      RunBatch(evaluation, b);
      return;
    } catch (const EpisodesLostError& e) {
      // Nothing of the batch was published or learnt from yet: the same episodes (indices and
      // seeds) run again from a reset, which also gives the envs new episodes.
      discarded_episodes_ += spec_.num_envs;
      if (observer_ != nullptr) observer_->OnEpisodesDiscarded(spec_.num_envs, e.what());
      if (lost >= kMaxLostBatches) {
        throw std::runtime_error(std::string(e.what()) + ", " + std::to_string(lost) +
                                 " batches in a row");
      }
    }
  }
}

void Trainer::RunBatch(bool evaluation, EpisodeBatch* b) {
  const int n = spec_.num_envs, steps = spec_.max_steps;
  const double env_start = MonotonicSeconds();
  ResetEnvs(evaluation, b);
  const bool random =
      !evaluation && episodes_done_ < config_.random_episodes && learner_->TakesRandomEpisodes();
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  inputs_.resize(static_cast<size_t>(n * input_dim()));
  scratch_obs_.resize(static_cast<size_t>(n * spec_.obs_dim));
  actions_.resize(static_cast<size_t>(n * spec_.action_dim));
  actions_d_.resize(actions_.size());
  router_.BeginEpisodes(n);
  for (int t = 0; t <= steps; ++t) {
    RecordStates(t, b);
    if (t == steps) break;
    NormalizeInputs(obs_norm_, goal_norm_, scratch_obs_.data(), b->goal.data(), n, inputs_.data());
    if (random) {
      for (auto& a : actions_) a = uniform(rng_);
    } else {
      learner_->Act(inputs_.data(), n, t, evaluation, actions_.data());
      if (router_.active() && !(evaluation && eval_policy_)) Route(evaluation, t, b);
    }
    ExecuteActions(t, b);
  }
  env_seconds_ += MonotonicSeconds() - env_start;
}

void Trainer::ResetEnvs(bool evaluation, EpisodeBatch* b) {
  const int n = spec_.num_envs, steps = spec_.max_steps;
  b->n = n;
  b->steps = steps;
  b->obs_dim = spec_.obs_dim;
  b->goal_dim = spec_.goal_dim;
  b->action_dim = spec_.action_dim;
  b->episode.resize(static_cast<size_t>(n));
  b->obs.resize(static_cast<size_t>(n * (steps + 1) * spec_.obs_dim));
  b->achieved.resize(static_cast<size_t>(n * (steps + 1) * spec_.goal_dim));
  b->goal.resize(static_cast<size_t>(n * spec_.goal_dim));
  b->action.resize(static_cast<size_t>(n * steps * spec_.action_dim));
  b->reward.resize(static_cast<size_t>(n * steps));
  b->success.assign(static_cast<size_t>(n), 0);
  b->source.assign(static_cast<size_t>(n * steps), rl::kSourcePolicy);
  b->u_model.assign(static_cast<size_t>(n * steps), 0.0f);
  b->u_aleatoric.assign(static_cast<size_t>(n * steps), 0.0f);
  b->u_reward.assign(static_cast<size_t>(n * steps), 0.0f);
  b->q_gap.assign(static_cast<size_t>(n * steps), 0.0f);
  b->bayes_adv.assign(static_cast<size_t>(n * steps), 0.0f);
  b->critic_adv.assign(static_cast<size_t>(n * steps), 0.0f);
  b->noise.assign(static_cast<size_t>(n * steps), 0.0f);
  b->random.assign(static_cast<size_t>(n * steps), 0);
  b->has_critic = false;
  std::vector<int64_t> seeds(static_cast<size_t>(n));
  b->grasped.assign(static_cast<size_t>(n), 0);
  for (int i = 0; i < n; ++i) {
    b->episode[static_cast<size_t>(i)] = episodes_done_ + i;
    if (!evaluation) b->grasped[static_cast<size_t>(i)] = StartsGrasped(episodes_done_ + i);
    seeds[static_cast<size_t>(i)] = config_.seed * 1000003 + episodes_done_ + i +
                                    (evaluation ? kEvalSeedOffset + batches_ * n : 0);
  }
  const bool record =
      evaluation ? config_.record_eval && (config_.record_eval_episodes <= 0 ||
                                           eval_episode_ < config_.record_eval_episodes)
                 : config_.record_every > 0 && (episodes_done_ / n) % config_.record_every == 0;
  const bool any_grasped =
      std::any_of(b->grasped.begin(), b->grasped.end(), [](uint8_t g) { return g != 0; });
  if (record) {
    env_.SetRecordLabel(evaluation ? static_cast<int32_t>(evaluations_) : 0,
                        evaluation ? eval_episode_ : 0, config_.algorithm, config_.bayes);
  }
  env_.Reset(seeds, record, episodes_done_, any_grasped ? b->grasped : std::vector<uint8_t>{});
}

void Trainer::RecordStates(int t, EpisodeBatch* b) {
  const int steps = b->steps, od = spec_.obs_dim, gd = spec_.goal_dim;
  for (int i = 0; i < b->n; ++i) {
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
}

void Trainer::Route(bool evaluation, int t, EpisodeBatch* b) {
  const int n = b->n, ad = spec_.action_dim;
  const size_t na = static_cast<size_t>(n * ad);
  // a_pi as the policy proposed it (exploring in training), and its mean action mu.
  policy_.assign(actions_.begin(), actions_.end());
  mean_.resize(na);
  const bool have_mean = !evaluation && learner_->MeanAction(inputs_.data(), n, mean_.data());
  if (!have_mean) mean_ = policy_;  // evaluation: a_pi is the mean action
  const uint8_t* random = evaluation ? nullptr : learner_->random_rows();
  const bool kept = kept_exploration_ && have_mean;
  if (kept) actions_ = mean_;  // the selector chooses between mu and the network's action
  bool replaced =
      router_.Route(inputs_.data(), n, evaluation, episodes_done_, learner_->critic(), &actions_);
  const bool policy_only = policy_exploration_ && !evaluation;
  if (policy_only && replaced) {
    actions_ = policy_;  // the uncertainties are kept, the selector's choice is not
    router_.SetExecuted(actions_);
    replaced = false;
  }
  const rl::Selection& selection = router_.selection();
  for (int i = 0; i < n; ++i) {
    const size_t cell = static_cast<size_t>(i * b->steps + t), e = static_cast<size_t>(i);
    b->source[cell] = policy_only ? rl::kSourcePolicy : selection.source[e];
    b->u_model[cell] = selection.u_model[e];
    b->u_aleatoric[cell] = selection.u_aleatoric[e];
    b->u_reward[cell] = selection.u_reward[e];
    b->random[cell] = random != nullptr && random[i] != 0 ? 1 : 0;
    if (!kept) continue;
    // Kept exploration: a random action runs as drawn, a Bayesian choice gets a_pi - mu.
    float* row = &actions_[e * static_cast<size_t>(ad)];
    const float* pi = &policy_[e * static_cast<size_t>(ad)];
    const float* mu = &mean_[e * static_cast<size_t>(ad)];
    if (b->source[cell] != rl::kSourceBayes || b->random[cell] != 0) {
      std::copy_n(pi, ad, row);
      b->source[cell] = rl::kSourcePolicy;
    } else {
      for (int k = 0; k < ad; ++k) row[k] = std::clamp(row[k] + pi[k] - mu[k], -1.0f, 1.0f);
    }
  }
  if (kept) {
    replaced = false;
    for (int i = 0; i < n; ++i) {
      replaced = replaced || b->source[static_cast<size_t>(i * b->steps + t)] == rl::kSourceBayes;
    }
    router_.SetExecuted(actions_);
  }
  Diagnose(kept ? mean_ : policy_, t, b);
  step_source_.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    step_source_[static_cast<size_t>(i)] = b->source[static_cast<size_t>(i * b->steps + t)];
  }
  env_.SetStepSource(step_source_.data());
  if (replaced) {
    learner_->ActionsReplaced(inputs_.data(), actions_.data(), step_source_.data(), n, t,
                              evaluation);
  }
  env_.SetStepUncertainty(router_.step_uncertainty());
}

void Trainer::Diagnose(const std::vector<float>& reference, int t, EpisodeBatch* b) {
  const int n = b->n, ad = spec_.action_dim, in = input_dim();
  const rl::Selection& selection = router_.selection();
  const size_t na = static_cast<size_t>(n * ad), ni = static_cast<size_t>(n * in);
  const bool have_hat = selection.mean_action.size() >= na &&
                        selection.mean_advantage.size() >= static_cast<size_t>(n);
  for (int i = 0; i < n; ++i) {
    const size_t cell = static_cast<size_t>(i * b->steps + t), e = static_cast<size_t>(i);
    double norm = 0.0;
    for (int k = 0; k < ad; ++k) {
      const double d = policy_[e * static_cast<size_t>(ad) + static_cast<size_t>(k)] -
                       mean_[e * static_cast<size_t>(ad) + static_cast<size_t>(k)];
      norm += d * d;
    }
    b->noise[cell] = static_cast<float>(std::sqrt(norm));
    b->bayes_adv[cell] = have_hat ? selection.mean_advantage[e] : 0.0f;
  }
  QFunction* critic = learner_->critic();
  if (critic == nullptr) return;
  // One critic pass over [s, a_pi], [s, a_executed], [s, a_hat] (a_hat: the reference without
  // a reply's diagnostics). Draws nothing, so the run's returns do not change.
  diag_inputs_.resize(3 * ni);
  diag_actions_.resize(3 * na);
  diag_q_.resize(static_cast<size_t>(3 * n));
  for (size_t r = 0; r < 3; ++r) std::copy_n(inputs_.data(), ni, &diag_inputs_[r * ni]);
  std::copy_n(policy_.data(), na, &diag_actions_[0]);
  std::copy_n(actions_.data(), na, &diag_actions_[na]);
  const std::vector<float>& hat = have_hat ? selection.mean_action : reference;
  std::copy_n(hat.data(), na, &diag_actions_[2 * na]);
  critic->QValues(diag_inputs_.data(), diag_actions_.data(), 3 * n, diag_q_.data());
  // The advantage g(a_hat) is over the action the selector was asked about (`reference`).
  diag_ref_q_.resize(static_cast<size_t>(n));
  if (&reference == &policy_) {
    std::copy_n(diag_q_.data(), n, diag_ref_q_.data());
  } else {
    critic->QValues(inputs_.data(), reference.data(), n, diag_ref_q_.data());
  }
  for (int i = 0; i < n; ++i) {
    const size_t cell = static_cast<size_t>(i * b->steps + t), e = static_cast<size_t>(i);
    if (b->source[cell] == rl::kSourceBayes) {
      b->q_gap[cell] = diag_q_[static_cast<size_t>(n) + e] - diag_q_[e];
    }
    b->critic_adv[cell] = diag_q_[static_cast<size_t>(2 * n) + e] - diag_ref_q_[e];
  }
  b->has_critic = true;
}

void Trainer::ExecuteActions(int t, EpisodeBatch* b) {
  const int ad = spec_.action_dim, steps = b->steps;
  for (int i = 0; i < b->n; ++i) {
    for (int k = 0; k < ad; ++k) {
      const float a = std::clamp(actions_[static_cast<size_t>(i * ad + k)], -1.0f, 1.0f);
      b->action[static_cast<size_t>((i * steps + t) * ad + k)] = a;
      actions_d_[static_cast<size_t>(i * ad + k)] = a;
    }
  }
  env_.Step(actions_d_.data());
}

void Trainer::AddDemonstration(const rl::Episode& e) {
  LearnerContext c = context();
  learner_->AddDemonstration(e, c);
}

void Trainer::BeginTimeline(int64_t timeline) {
  timeline_ = timeline;
  timeline_start_ = records_;
}

void Trainer::Publish(const EpisodeBatch& b, bool evaluation) {
  const EpisodeLabels labels{config_.run_id, spec_.task, config_.algorithm, config_.bayes,
                             config_.seed};
  for (int i = 0; i < b.n; ++i) {
    episode_summary_t s = MakeEpisodeSummary(b, i, evaluation, labels, env_steps_,
                                             MonotonicSeconds() - start_s_, WallMicros());
    s.record = records_++;
    s.timeline = timeline_;
    s.timeline_start = timeline_start_;
    if (!evaluation && !s.grasped_start) {
      returns_.push_back(s.episode_return);
      successes_.push_back(s.success ? 1 : 0);
    }
    if (observer_ == nullptr) continue;
    if (evaluation && !config_.eval_data) {
      observer_->OnEpisode(s, nullptr);
      continue;
    }
    const episode_data_t d = MakeEpisodeData(b, i, config_.run_id, s.utime);
    observer_->OnEpisode(s, &d);
  }
}

void Trainer::PublishStats() {
  if (observer_ == nullptr) return;
  const TrainStats a = learner_->stats();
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
  s.degraded_steps = router_.degraded_steps();
  s.updates_per_s = update_seconds_ > 0 ? static_cast<double>(updates_) / update_seconds_ : 0.0;
  const double elapsed = MonotonicSeconds() - start_s_;
  s.env_steps_per_s = elapsed > 0 ? static_cast<double>(env_steps_) / elapsed : 0.0;
  observer_->OnTrainStats(s);
}

bool MakePolicySnapshot(const TargetNetworks& target, const rl::ObservationNormalizer& obs_norm,
                        const rl::ObservationNormalizer& goal_norm, policy_snapshot_t* s) {
  if (target.actor == nullptr || target.critics.empty()) return false;
  s->gamma = target.gamma;
  s->algorithm = target.algorithm;
  s->actor_sizes = target.actor->config().layer_sizes;
  s->critic_sizes = target.critics.front()->config().layer_sizes;
  s->num_actor_sizes = static_cast<int32_t>(s->actor_sizes.size());
  s->num_critic_sizes = static_cast<int32_t>(s->critic_sizes.size());
  s->num_critics = static_cast<int32_t>(target.critics.size());
  s->params.clear();
  std::vector<nn::Mlp*> networks = {target.actor};
  networks.insert(networks.end(), target.critics.begin(), target.critics.end());
  for (nn::Mlp* net : networks) {
    // Per layer W then b, in the order PolicyTargets reads them back.
    for (int l = 0; l < net->num_layers(); ++l) {
      const nn::Linear& layer = net->layer(l);
      s->params.insert(s->params.end(), layer.weight().data(),
                       layer.weight().data() + layer.weight().size());
      s->params.insert(s->params.end(), layer.bias().data(),
                       layer.bias().data() + layer.bias().size());
    }
  }
  s->num_params = static_cast<int32_t>(s->params.size());
  s->obs_dim = obs_norm.dim();
  s->obs_mean = obs_norm.mean();
  s->obs_std = obs_norm.std();
  s->goal_dim = goal_norm.dim();
  s->goal_mean = goal_norm.mean();
  s->goal_std = goal_norm.std();
  return true;
}

void Trainer::MaybePublishSnapshot() {
  const int every = config_.policy_snapshot_every;
  if (every <= 0 || observer_ == nullptr || updates_ <= snapshot_updates_ || updates_ == 0) return;
  // Once after the first update (of this process), then every `every` training episodes.
  if (snapshot_updates_ >= 0 && episodes_done_ / every == snapshot_episode_ / every) return;
  if (!MakePolicySnapshot(learner_->target_networks(), obs_norm_, goal_norm_, &snapshot_)) return;
  snapshot_.utime = WallMicros();
  snapshot_.run_id = config_.run_id;
  snapshot_.episode = episodes_done_;
  snapshot_.counter = updates_;  // grows across a resume too: the service keeps the newest
  snapshot_updates_ = updates_;
  snapshot_episode_ = episodes_done_;
  observer_->OnPolicySnapshot(snapshot_);
}

void Trainer::Train(int max_batches) {
  int done = 0;
  while (episodes_done_ < config_.episodes && (max_batches < 0 || done < max_batches)) {
    RunEpisodes(false, batch_.get());
    env_steps_ += static_cast<int64_t>(batch_->n) * batch_->steps;
    LearnerContext c = context();
    learner_->Learn(*batch_, c);
    Publish(*batch_, false);
    episodes_done_ += batch_->n;
    ++batches_;
    ++done;
    MaybePublishSnapshot();
    if (config_.stats_every > 0 && batches_ % config_.stats_every == 0) PublishStats();
    // Not after the last batch: the final evaluation every run ends with measures that policy.
    if (config_.eval_every > 0 && episodes_done_ < config_.episodes &&
        (episodes_done_ / batch_->n) % std::max<int64_t>(1, config_.eval_every / batch_->n) == 0) {
      Evaluate(config_.eval_episodes);
    }
  }
}

evaluation_result_t Trainer::Evaluate(int n) {
  std::vector<double> returns;
  int successes = 0;
  EpisodeBatch eval;
  ++evaluations_;
  eval_episode_ = 0;
  while (static_cast<int>(returns.size()) < n) {
    RunEpisodes(true, &eval);
    eval_episode_ += eval.n;
    Publish(eval, true);
    ++batches_;  // distinct evaluation seeds per batch
    for (int i = 0; i < eval.n && static_cast<int>(returns.size()) < n; ++i) {
      returns.push_back(EpisodeReturn(eval, i));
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
  result.record = records_++;
  result.timeline = timeline_;
  result.timeline_start = timeline_start_;
  if (observer_) observer_->OnEvaluation(result);
  return result;
}

}  // namespace bdrl::agent
