#include "uncertainty_service/uncertainty_server.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "common/clock.h"
#include "common/nn/serialize.h"
#include "common/splitmix64.h"

namespace bdrl::uncertainty {
namespace {

// A request's normalised state values are within the normaliser's clip range; beyond this they
// are clamped.
constexpr float kStateBound = 5.0f;

// Checks an array of n rows of `cols` finite values; writes the reason on failure.
bool CheckRows(const std::vector<std::vector<float>>& rows, int n, int cols, const char* name,
               std::string* error) {
  if (static_cast<int>(rows.size()) != n) {
    *error = std::string(name) + " has " + std::to_string(rows.size()) + " rows, num_envs is " +
             std::to_string(n);
    return false;
  }
  for (int i = 0; i < n; ++i) {
    const auto& row = rows[static_cast<size_t>(i)];
    if (static_cast<int>(row.size()) != cols) {
      *error = std::string(name) + "[" + std::to_string(i) + "] has " + std::to_string(row.size()) +
               " values, expected " + std::to_string(cols);
      return false;
    }
    for (int j = 0; j < cols; ++j) {
      if (!std::isfinite(row[static_cast<size_t>(j)])) {
        *error = std::string(name) + "[" + std::to_string(i) + "][" + std::to_string(j) + "] is " +
                 (std::isnan(row[static_cast<size_t>(j)]) ? "NaN" : "Inf");
        return false;
      }
    }
  }
  return true;
}

bool AllFinite(const std::vector<float>& v) {
  return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
}

template <typename Rows>
void Flatten(const Rows& rows, std::vector<float>* out) {
  out->clear();
  for (const auto& row : rows) out->insert(out->end(), row.begin(), row.end());
}

int CheckedCacheSize(const UncertaintyServerConfig& config) {
  if (config.max_envs < 1 || config.reply_cache < 1) {
    throw std::invalid_argument("UncertaintyServer: max_envs and reply_cache must be >= 1");
  }
  return config.reply_cache;
}

ReferenceTrackerConfig ReferenceConfig(const UncertaintyServerConfig& config) {
  ReferenceTrackerConfig r;
  r.obs_dim = config.network.state_dim - config.goal_dim;
  r.goal_dim = config.goal_dim;
  r.action_dim = config.network.action_dim;
  r.capacity = config.reference_states;
  r.stride = config.reference_stride;
  r.mc_samples = config.estimator.mc_samples;
  return r;
}

}  // namespace

// Both copies of B_phi start from the same draw of the initial weights.
UncertaintyServer::Serving::Serving(const UncertaintyServerConfig& config, uint64_t init_seed)
    : net(std::make_unique<BayesianNetwork>(config.network, init_seed)),
      params(net->parameters()),
      estimator(*net, config.estimator),
      cache(CheckedCacheSize(config)) {}

UncertaintyServer::UncertaintyServer(const UncertaintyServerConfig& config)
    : config_(config),
      selector_(config.selector),
      net_(std::make_unique<BayesianNetwork>(config.network, SplitMix64(config.seed))),
      params_(net_->parameters()),
      trainer_(*net_, config.network.state_dim - config.goal_dim, config.goal_dim, config.trainer,
               config.seed),
      reference_(ReferenceConfig(config), SplitMix64(config.seed ^ 0x5EED)),
      serving_(config, SplitMix64(config.seed)) {
  ids_.requests = counters_.Register("requests");
  ids_.replies = counters_.Register("replies");
  ids_.duplicates = counters_.Register("duplicates");
  ids_.bad_request = counters_.Register("bad_request");
  ids_.decode_error = counters_.Register("decode_error");
  ids_.episodes_seen = counters_.Register("episodes_seen");
  ids_.updates = counters_.Register("updates");
  ids_.bad_episode = counters_.Register("bad_episode");
  ids_.foreign = counters_.Register("foreign");
  ids_.snapshots = counters_.Register("snapshots");
  ids_.bad_snapshot = counters_.Register("bad_snapshot");
  ids_.stale_snapshot = counters_.Register("stale_snapshot");
  ids_.foreign_snapshot = counters_.Register("foreign_snapshot");
  // Updates whose configured variant target had no snapshot yet and used the default one.
  ids_.mc_fallback = counters_.Register("mc_fallback");
  ids_.executed_fallback = counters_.Register("executed_fallback");
  ids_.bad_network_action = counters_.Register("bad_network_action");
  ids_.rolled_back = counters_.Register("rolled_back_episodes");
}

bool UncertaintyServer::warm() const {
  return episodes_ >= config_.warmup_episodes && updates_done_ >= config_.warmup_updates;
}

int UncertaintyServer::RegisterCounter(const std::string& name) { return counters_.Register(name); }

void UncertaintyServer::Count(int index, int64_t amount) { counters_.Add(index, amount); }

CounterSet UncertaintyServer::counters() const { return counters_.Snapshot(); }

std::vector<nn::Parameter> UncertaintyServer::parameters() { return params_; }

std::vector<nn::NamedTensor> UncertaintyServer::CheckpointTensors(
    const std::vector<nn::TensorInfo>* file) {
  std::vector<nn::NamedTensor> tensors = nn::ValuesOf(params_);
  for (const nn::NamedTensor& t : trainer_.State(file)) tensors.push_back(t);
  reference_.AppendCheckpointTensors(file, &tensors);
  return tensors;
}

void UncertaintyServer::SaveCheckpoint(const std::string& path) {
  std::lock_guard<std::mutex> lock(train_mutex_);
  nn::SaveTensors(path, CheckpointTensors(nullptr));
  trainer_.ReleaseState();  // the replay's copy: as large as the replay itself
}

void UncertaintyServer::LoadCheckpoint(const std::string& path) {
  std::lock_guard<std::mutex> lock(train_mutex_);
  const std::vector<nn::TensorInfo> file = nn::ReadTensorInfo(path);
  nn::LoadTensors(path, CheckpointTensors(&file));  // all or nothing
  reference_.DecodeLoaded();
  trainer_.LoadedState();
  reference_.ApplyLoaded();
  episodes_ = trainer_.episodes();
  updates_done_ = trainer_.updates();
  SyncServingWeights();
}

void UncertaintyServer::SyncServingWeights() {
  std::lock_guard<std::mutex> lock(serving_.mutex);
  for (size_t i = 0; i < params_.size(); ++i) *serving_.params[i].value = *params_[i].value;
  serving_.snapshot = false;
}

WeightSnapshot UncertaintyServer::Snapshot(int64_t key) {
  std::lock_guard<std::mutex> lock(train_mutex_);
  WeightSnapshot s;
  s.key = key;
  s.values.reserve(params_.size());
  for (const nn::Parameter& p : params_) s.values.push_back(*p.value);
  s.warm = warm();
  return s;
}

UncertaintyServer::Outcome UncertaintyServer::HandleRequest(const uncertainty_request_t& request,
                                                            const uncertainty_reply_t** reply) {
  return HandleRequest(request, reply, nullptr, static_cast<uint64_t>(request.seq));
}

UncertaintyServer::Outcome UncertaintyServer::HandleRequest(const uncertainty_request_t& request,
                                                            const uncertainty_reply_t** reply,
                                                            const WeightSnapshot* weights,
                                                            uint64_t mask_stream) {
  *reply = nullptr;
  if (!config_.run_id.empty() && request.run_id != config_.run_id) {
    Count(ids_.foreign);
    return Outcome::kForeign;
  }
  Count(ids_.requests);
  Count(ids_.replies);
  std::lock_guard<std::mutex> lock(serving_.mutex);
  if (const uncertainty_reply_t* kept = serving_.cache.Find(request.seq, request.run_id)) {
    Count(ids_.duplicates);
    *reply = kept;
    return Outcome::kDuplicate;
  }
  if (weights != nullptr && (!serving_.snapshot || serving_.key != weights->key)) {
    for (size_t i = 0; i < serving_.params.size(); ++i) {
      *serving_.params[i].value = weights->values[i];
    }
    serving_.key = weights->key;
    serving_.snapshot = true;
  }
  uncertainty_reply_t* slot = serving_.cache.Claim();
  Answer(request, weights != nullptr ? weights->warm : warm(), mask_stream, slot);
  counters_.SetRunId(request.run_id);
  *reply = slot;
  return Outcome::kAnswered;
}

bool UncertaintyServer::Validate(const uncertainty_request_t& r, std::string* error) const {
  const int sd = config_.network.state_dim, k = config_.network.action_dim;
  if (r.num_envs < 1 || r.num_envs > config_.max_envs) {
    *error = "num_envs " + std::to_string(r.num_envs) + " outside [1, " +
             std::to_string(config_.max_envs) + "]";
    return false;
  }
  if (r.state_dim != sd) {
    *error = "state_dim " + std::to_string(r.state_dim) + ", this service expects " +
             std::to_string(sd) + " (normalised [observation, desired_goal])";
    return false;
  }
  if (r.action_dim != k) {
    *error = "action_dim " + std::to_string(r.action_dim) + ", expected " + std::to_string(k);
    return false;
  }
  return CheckRows(r.state, r.num_envs, sd, "state", error) &&
         CheckRows(r.prev_action, r.num_envs, k, "prev_action", error) &&
         CheckRows(r.policy_action, r.num_envs, k, "policy_action", error);
}

void UncertaintyServer::Answer(const uncertainty_request_t& request, bool active,
                               uint64_t mask_stream, uncertainty_reply_t* reply) {
  reply->utime = WallMicros();
  reply->run_id = request.run_id;
  reply->seq = request.seq;
  std::string error;
  if (!Validate(request, &error)) {
    Count(ids_.bad_request);
    reply->status = uncertainty_reply_t::STATUS_BAD_REQUEST;
    reply->error = error;
    reply->num_envs = reply->action_dim = 0;
    reply->action.clear();
    reply->source.clear();
    reply->u_model.clear();
    reply->u_aleatoric.clear();
    reply->u_reward.clear();
    reply->acceptance_rate.clear();
    reply->mean_action.clear();
    reply->mean_advantage.clear();
    return;
  }
  const int n = request.num_envs, k = request.action_dim;
  Serving& s = serving_;
  Flatten(request.state, &s.state);
  Flatten(request.prev_action, &s.prev_action);
  Flatten(request.policy_action, &s.policy_action);
  // The action space is [-1, 1]; a request's actions outside it (only a broken or hostile
  // client sends them) are clamped, so that no reply leaves it.
  for (float& a : s.prev_action) a = std::clamp(a, -1.0f, 1.0f);
  for (float& a : s.policy_action) a = std::clamp(a, -1.0f, 1.0f);
  // States are normalised, so within the normaliser's clip range (+-5); a huge finite value would
  // overflow the network's activations into Inf and NaN.
  for (float& x : s.state) x = std::clamp(x, -kStateBound, kStateBound);
  // The request's dropout masks and chain draws: one stream per (seed, mask_stream).
  nn::Rng rng(SplitMix64(config_.seed ^ SplitMix64(mask_stream)));
  s.estimator.Estimate(s.state.data(), s.prev_action.data(), s.policy_action.data(), n, rng);
  if (config_.estimator.thompson && active && !request.evaluation) {
    // One omega per (env, episode): the same seed at every step of the episode.
    s.thompson_seeds.resize(static_cast<size_t>(n));
    const uint64_t episode_stream = SplitMix64(
        config_.seed ^ SplitMix64(~uint64_t{0} ^ static_cast<uint64_t>(request.episode)));
    for (int e = 0; e < n; ++e) {
      s.thompson_seeds[static_cast<size_t>(e)] =
          SplitMix64(episode_stream + static_cast<uint64_t>(e));
    }
    s.estimator.ThompsonSample(s.state.data(), s.prev_action.data(), s.policy_action.data(), n,
                               s.thompson_seeds.data());
  }

  reply->status = active ? uncertainty_reply_t::STATUS_OK : uncertainty_reply_t::STATUS_WARMING_UP;
  reply->error.clear();
  reply->num_envs = n;
  reply->action_dim = k;
  reply->action.resize(static_cast<size_t>(n));
  reply->source.resize(static_cast<size_t>(n));
  reply->u_model.resize(static_cast<size_t>(n));
  reply->u_aleatoric.resize(static_cast<size_t>(n));
  reply->u_reward.resize(static_cast<size_t>(n));
  reply->acceptance_rate.resize(static_cast<size_t>(n));
  reply->mean_action.resize(static_cast<size_t>(n));
  reply->mean_advantage.resize(static_cast<size_t>(n));
  const float tau = selector_.Temperature(request.episode);
  for (int e = 0; e < n; ++e) {
    const auto i = static_cast<size_t>(e);
    const EnvEstimate& est = s.estimator.estimate(e);
    CandidateScores scores;
    scores.policy_score = est.policy_score;
    scores.mean_score = est.mean_score;
    scores.mean_advantage = est.mean_advantage;
    scores.proposal_scores = s.estimator.proposal_scores(e);
    scores.proposal_advantages = s.estimator.proposal_advantages(e);
    scores.num_proposals = config_.estimator.proposals;
    const ActionChoice choice = selector_.Choose(scores, active, request.evaluation, tau, rng);
    const float* chosen = &s.policy_action[i * static_cast<size_t>(k)];
    if (choice.candidate == ActionChoice::kMean) chosen = s.estimator.mean_action(e);
    if (choice.candidate >= 0) chosen = s.estimator.proposal(e, choice.candidate);
    bool bayes = choice.bayes();
    // A network broken by its training (NaN weights) must not reach the robot: the policy's
    // action runs instead, counted.
    if (!std::all_of(chosen, chosen + k, [](float a) { return std::isfinite(a); })) {
      Count(ids_.bad_network_action);
      chosen = &s.policy_action[i * static_cast<size_t>(k)];
      bayes = false;
    }
    s.window_accepted += choice.accepted;
    s.window_proposals += choice.proposals;
    reply->action[i].assign(chosen, chosen + k);
    reply->source[i] =
        bayes ? uncertainty_reply_t::SOURCE_BAYES : uncertainty_reply_t::SOURCE_POLICY;
    reply->u_model[i] = est.u_model;
    reply->u_aleatoric[i] = est.u_aleatoric;
    reply->u_reward[i] = est.u_reward;
    reply->acceptance_rate[i] = choice.acceptance;
    const float* mean = s.estimator.mean_action(e);
    reply->mean_action[i].assign(mean, mean + k);
    reply->mean_advantage[i] = active ? est.mean_advantage : 0.0f;
  }
}

int UncertaintyServer::RollBackTo(int64_t first) {
  std::lock_guard<std::mutex> lock(train_mutex_);
  if (first < 0 || first >= episodes_) return 0;
  // The replay holds the newest episodes in order; the ones from `first` on are its last ones.
  const int dropped = trainer_.RollBack(first, static_cast<int>(episodes_ - first));
  episodes_ = trainer_.episodes();
  counters_.Add(ids_.rolled_back, dropped);
  return dropped;
}

bool UncertaintyServer::AddEpisode(const episode_data_t& d, std::string* error) {
  error->clear();
  if (!config_.run_id.empty() && d.run_id != config_.run_id) {
    Count(ids_.foreign);
    return false;
  }
  std::lock_guard<std::mutex> lock(train_mutex_);
  const int gd = config_.goal_dim, k = config_.network.action_dim;
  const int od = config_.network.state_dim - gd, steps = config_.trainer.max_steps;
  if (d.num_steps != steps || d.num_states != steps + 1 || d.obs_dim != od || d.action_dim != k) {
    *error = "episode " + std::to_string(d.episode) + ": num_steps " + std::to_string(d.num_steps) +
             ", obs_dim " + std::to_string(d.obs_dim) + ", action_dim " +
             std::to_string(d.action_dim) + "; expected " + std::to_string(steps) + ", " +
             std::to_string(od) + ", " + std::to_string(k);
  } else {
    episode_.num_steps = steps;
    Flatten(d.observation, &episode_.obs);
    Flatten(d.achieved_goal, &episode_.achieved);
    episode_.goal.assign(d.desired_goal, d.desired_goal + 3);
    Flatten(d.action, &episode_.action);
    if (!AllFinite(episode_.obs) || !AllFinite(episode_.achieved) || !AllFinite(episode_.goal) ||
        !AllFinite(episode_.action)) {
      *error = "episode " + std::to_string(d.episode) + " has NaN or Inf values";
    } else if (gd != 3) {
      *error = "goal_dim must be 3 for episode_data_t";
    }
  }
  if (error->empty()) {
    try {
      trainer_.AddEpisode(episode_);
    } catch (const std::invalid_argument& e) {
      *error = e.what();
    }
  }
  if (!error->empty()) {
    Count(ids_.bad_episode);
    return false;
  }
  Count(ids_.episodes_seen);
  counters_.SetRunId(d.run_id);
  reference_.Keep(episode_);
  episodes_ = trainer_.episodes();
  return true;
}

bool UncertaintyServer::AddPolicySnapshot(const policy_snapshot_t& m, std::string* error) {
  PolicySnapshot s;
  s.run_id = m.run_id;
  s.episode = m.episode;
  s.counter = m.counter;
  s.algorithm = m.algorithm;
  s.gamma = m.gamma;
  s.actor_sizes.assign(m.actor_sizes.begin(), m.actor_sizes.end());
  s.critic_sizes.assign(m.critic_sizes.begin(), m.critic_sizes.end());
  s.num_critics = m.num_critics;
  s.obs_mean = m.obs_mean;
  s.obs_std = m.obs_std;
  s.goal_mean = m.goal_mean;
  s.goal_std = m.goal_std;
  s.params = m.params;
  SnapshotProblem problem;
  {
    std::lock_guard<std::mutex> lock(train_mutex_);
    problem = trainer_.LoadPolicySnapshot(s, config_.run_id, error);
  }
  switch (problem) {
    case SnapshotProblem::kNone:
      Count(ids_.snapshots);
      return true;
    case SnapshotProblem::kForeign:
      Count(ids_.foreign_snapshot);
      return false;
    case SnapshotProblem::kStale:
      Count(ids_.stale_snapshot);
      return false;
    case SnapshotProblem::kBadLayout:
    case SnapshotProblem::kNotFinite:
      break;
  }
  Count(ids_.bad_snapshot);
  return false;
}

int64_t UncertaintyServer::policy_snapshot_counter() const {
  std::lock_guard<std::mutex> lock(train_mutex_);
  const PolicyTargets& t = trainer_.policy_targets();
  return t.ready() ? t.snapshot().counter : -1;
}

double UncertaintyServer::ReferenceModelUncertainty() {
  std::lock_guard<std::mutex> lock(train_mutex_);
  return reference_.ModelUncertainty(*net_, trainer_);
}

std::vector<float> UncertaintyServer::DropoutRates() const {
  std::lock_guard<std::mutex> lock(train_mutex_);
  std::vector<float> rates;
  for (const nn::Mlp* mlp : {&net_->trunk(), &net_->action_head()}) {
    for (int l = 0; l < mlp->num_layers(); ++l) rates.push_back(mlp->dropout_rate(l));
  }
  return rates;
}

TrainStats UncertaintyServer::Train(bool sync_serving) {
  std::lock_guard<std::mutex> lock(train_mutex_);
  last_train_ = trainer_.Update();
  if (sync_serving) SyncServingWeights();  // requests see each update as soon as it is done
  updates_done_ = trainer_.updates();
  Count(ids_.updates);
  if (last_train_.return_fallback) Count(ids_.mc_fallback);
  if (last_train_.action_fallback) Count(ids_.executed_fallback);
  return last_train_;
}

training_stats_t UncertaintyServer::TakeStats(int64_t utime) {
  training_stats_t s{};
  s.utime = utime;
  s.run_id = config_.run_id.empty() ? counters_.run_id() : config_.run_id;
  s.source = "uncertainty";
  s.algorithm = "bayes";
  {
    std::lock_guard<std::mutex> lock(train_mutex_);
    s.episode = trainer_.episodes();
    s.env_steps = trainer_.episodes() * config_.trainer.max_steps;
    s.updates = trainer_.updates();
    s.bayes_action_loss = last_train_.action_loss;
    s.bayes_return_loss = last_train_.return_loss;
  }
  {
    std::lock_guard<std::mutex> lock(serving_.mutex);
    const Serving& w = serving_;
    s.acceptance_rate = w.window_proposals > 0 ? static_cast<double>(w.window_accepted) /
                                                     static_cast<double>(w.window_proposals)
                                               : 0.0;
    serving_.window_accepted = serving_.window_proposals = 0;
  }
  s.bayes_reference_u_model = ReferenceModelUncertainty();
  return s;
}

}  // namespace bdrl::uncertainty
