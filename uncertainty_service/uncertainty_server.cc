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

}  // namespace

UncertaintyServer::UncertaintyServer(const UncertaintyServerConfig& config)
    : config_(config),
      net_(std::make_unique<BayesianNetwork>(config.network, SplitMix64(config.seed))),
      serve_net_(std::make_unique<BayesianNetwork>(config.network, SplitMix64(config.seed))),
      params_(net_->parameters()),
      serve_params_(serve_net_->parameters()),
      trainer_(*net_, config.network.state_dim - config.goal_dim, config.goal_dim, config.trainer,
               config.seed),
      estimator_(*serve_net_, config.estimator),
      selector_(config.selector),
      reference_rng_(SplitMix64(config.seed ^ 0x5EED)) {
  if (config.max_envs < 1 || config.reply_cache < 1) {
    throw std::invalid_argument("UncertaintyServer: max_envs and reply_cache must be >= 1");
  }
  cache_.resize(static_cast<size_t>(config.reply_cache));
  cache_valid_.assign(cache_.size(), false);
  requests_ = counters_.Register("requests");
  replies_ = counters_.Register("replies");
  duplicates_ = counters_.Register("duplicates");
  bad_request_ = counters_.Register("bad_request");
  decode_error_ = counters_.Register("decode_error");
  episodes_seen_ = counters_.Register("episodes_seen");
  updates_ = counters_.Register("updates");
  bad_episode_ = counters_.Register("bad_episode");
  foreign_ = counters_.Register("foreign");
}

bool UncertaintyServer::warm() const {
  return episodes_ >= config_.warmup_episodes && updates_done_ >= config_.warmup_updates;
}

int UncertaintyServer::RegisterCounter(const std::string& name) {
  std::lock_guard<std::mutex> lock(counters_mutex_);
  return counters_.Register(name);
}

void UncertaintyServer::Count(int index, int64_t amount) {
  std::lock_guard<std::mutex> lock(counters_mutex_);
  counters_.Add(index, amount);
}

CounterSet UncertaintyServer::counters() const {
  std::lock_guard<std::mutex> lock(counters_mutex_);
  return counters_;
}

std::vector<nn::Parameter> UncertaintyServer::parameters() { return params_; }

std::vector<nn::NamedTensor> UncertaintyServer::CheckpointTensors(
    const std::vector<nn::TensorInfo>* file) {
  std::vector<nn::NamedTensor> tensors = nn::ValuesOf(params_);
  for (const nn::NamedTensor& t : trainer_.State(file)) tensors.push_back(t);
  const int od = config_.network.state_dim - config_.goal_dim, gd = config_.goal_dim;
  const int k = config_.network.action_dim;
  int rows = static_cast<int>(reference_goal_.size()) / gd;
  if (file != nullptr) {
    // A file without them has another layout, which LoadTensors then rejects.
    const nn::TensorInfo* saved = nn::FindTensor(*file, "server.reference_obs");
    rows = saved != nullptr ? static_cast<int>(saved->shape.at(0)) : 0;
  }
  reference_obs_state_.resize(rows, od);
  reference_goal_state_.resize(rows, gd);
  reference_prev_state_.resize(rows, k);
  if (file == nullptr) {
    std::copy(reference_obs_.begin(), reference_obs_.end(), reference_obs_state_.data());
    std::copy(reference_goal_.begin(), reference_goal_.end(), reference_goal_state_.data());
    std::copy(reference_prev_.begin(), reference_prev_.end(), reference_prev_state_.data());
  }
  reference_rng_state_ = nn::RngState(reference_rng_);
  tensors.push_back({"server.reference_obs", &reference_obs_state_});
  tensors.push_back({"server.reference_goal", &reference_goal_state_});
  tensors.push_back({"server.reference_prev", &reference_prev_state_});
  tensors.push_back(nn::NamedTensor::Uint64("server.reference_rng", &reference_rng_state_));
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
  nn::Rng reference_rng;
  nn::SetRngState(reference_rng_state_, &reference_rng);
  trainer_.LoadedState();
  const auto assign = [](const nn::Matrix& m, std::vector<float>* v) {
    v->assign(m.data(), m.data() + m.size());
  };
  assign(reference_obs_state_, &reference_obs_);
  assign(reference_goal_state_, &reference_goal_);
  assign(reference_prev_state_, &reference_prev_);
  reference_rng_ = reference_rng;
  episodes_ = trainer_.episodes();
  updates_done_ = trainer_.updates();
  SyncServingWeights();
}

void UncertaintyServer::SyncServingWeights() {
  std::lock_guard<std::mutex> lock(serve_mutex_);
  for (size_t i = 0; i < params_.size(); ++i) *serve_params_[i].value = *params_[i].value;
  serving_snapshot_ = false;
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
    Count(foreign_);
    return Outcome::kForeign;
  }
  Count(requests_);
  Count(replies_);
  std::lock_guard<std::mutex> lock(serve_mutex_);
  for (size_t i = 0; i < cache_.size(); ++i) {
    if (cache_valid_[i] && cache_[i].seq == request.seq && cache_[i].run_id == request.run_id) {
      Count(duplicates_);
      *reply = &cache_[i];
      return Outcome::kDuplicate;
    }
  }
  if (weights != nullptr && (!serving_snapshot_ || serving_key_ != weights->key)) {
    for (size_t i = 0; i < serve_params_.size(); ++i) *serve_params_[i].value = weights->values[i];
    serving_key_ = weights->key;
    serving_snapshot_ = true;
  }
  uncertainty_reply_t* slot = &cache_[cache_next_];
  cache_valid_[cache_next_] = true;
  cache_next_ = (cache_next_ + 1) % cache_.size();
  Answer(request, weights != nullptr ? weights->warm : warm(), mask_stream, slot);
  {
    std::lock_guard<std::mutex> counters_lock(counters_mutex_);
    last_run_id_ = request.run_id;
  }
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
    Count(bad_request_);
    reply->status = uncertainty_reply_t::STATUS_BAD_REQUEST;
    reply->error = error;
    reply->num_envs = reply->action_dim = 0;
    reply->action.clear();
    reply->source.clear();
    reply->u_model.clear();
    reply->u_aleatoric.clear();
    reply->u_reward.clear();
    reply->acceptance_rate.clear();
    return;
  }
  const int n = request.num_envs, k = request.action_dim;
  Flatten(request.state, &state_);
  Flatten(request.prev_action, &prev_action_);
  Flatten(request.policy_action, &policy_action_);
  nn::Rng rng(SplitMix64(config_.seed ^ SplitMix64(mask_stream)));
  estimator_.Estimate(state_.data(), prev_action_.data(), policy_action_.data(), n, rng);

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
  const float tau = selector_.Temperature(request.episode);
  for (int e = 0; e < n; ++e) {
    const auto i = static_cast<size_t>(e);
    const EnvEstimate& est = estimator_.estimate(e);
    const float* chosen = &policy_action_[i * static_cast<size_t>(k)];
    int8_t source = uncertainty_reply_t::SOURCE_POLICY;
    float acceptance = 0.0f;
    const bool advantage = config_.selector.advantage_score;
    const float margin = config_.selector.advantage_margin;
    if (active && request.evaluation) {
      // Greedy between a_pi and a_hat: by g (a_hat only if confidently better), or by f.
      if (advantage ? est.mean_advantage > margin : est.mean_score > est.policy_score) {
        chosen = estimator_.mean_action(e);
        source = uncertainty_reply_t::SOURCE_BAYES;
      }
    } else if (active) {
      const ChainResult chain =
          advantage
              ? MetropolisHastingsSelector::RunChain(margin, estimator_.proposal_advantages(e),
                                                     config_.estimator.proposals, tau, rng)
              : MetropolisHastingsSelector::RunChain(est.policy_score,
                                                     estimator_.proposal_scores(e),
                                                     config_.estimator.proposals, tau, rng);
      if (chain.state >= 0) {
        chosen = estimator_.proposal(e, chain.state);
        source = uncertainty_reply_t::SOURCE_BAYES;
      }
      acceptance = static_cast<float>(chain.acceptance_rate());
      window_accepted_ += chain.accepted;
      window_proposals_ += chain.proposals;
    }
    reply->action[i].assign(chosen, chosen + k);
    reply->source[i] = source;
    reply->u_model[i] = est.u_model;
    reply->u_aleatoric[i] = est.u_aleatoric;
    reply->u_reward[i] = est.u_reward;
    reply->acceptance_rate[i] = acceptance;
  }
  env_steps_ += n;
}

bool UncertaintyServer::AddEpisode(const episode_data_t& d, std::string* error) {
  error->clear();
  if (!config_.run_id.empty() && d.run_id != config_.run_id) {
    Count(foreign_);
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
    Count(bad_episode_);
    return false;
  }
  Count(episodes_seen_);
  {
    std::lock_guard<std::mutex> counters_lock(counters_mutex_);
    last_run_id_ = d.run_id;
  }
  KeepReferenceStates(episode_);
  episodes_ = trainer_.episodes();
  return true;
}

void UncertaintyServer::KeepReferenceStates(const rl::Episode& e) {
  const int od = config_.network.state_dim - config_.goal_dim, gd = config_.goal_dim;
  const int k = config_.network.action_dim, stride = std::max(1, config_.reference_stride);
  for (int t = 0; t < e.num_steps; t += stride) {
    if (static_cast<int>(reference_goal_.size()) >= config_.reference_states * gd) return;
    reference_obs_.insert(reference_obs_.end(), e.obs.begin() + t * od,
                          e.obs.begin() + (t + 1) * od);
    reference_goal_.insert(reference_goal_.end(), e.goal.begin(), e.goal.end());
    for (int j = 0; j < k; ++j) {
      reference_prev_.push_back(t == 0 ? 0.0f : e.action[static_cast<size_t>((t - 1) * k + j)]);
    }
  }
}

double UncertaintyServer::ReferenceModelUncertainty() {
  std::lock_guard<std::mutex> lock(train_mutex_);
  const int gd = config_.goal_dim, n = static_cast<int>(reference_goal_.size()) / gd;
  if (n == 0) return 0.0;
  const int in = net_->input_dim(), samples = config_.estimator.mc_samples;
  reference_x_.resize(n, in);
  trainer_.NormalizeInputs(reference_obs_.data(), reference_goal_.data(), reference_prev_.data(), n,
                           reference_x_.data());
  // T dropout samples of every state as one batched pass, rows i * T + t (as Estimate).
  reference_rows_.resize(static_cast<nn::Index>(n) * samples, in);
  for (int i = 0; i < n; ++i) {
    reference_rows_.middleRows(static_cast<nn::Index>(i) * samples, samples).rowwise() =
        reference_x_.row(i);
  }
  net_->ForwardPolicy(reference_rows_, reference_rng_);
  const nn::ConstMatrixMap a = net_->action();
  double total = 0.0;
  for (int i = 0; i < n; ++i) {
    total += ModelUncertainty(a.middleRows(static_cast<nn::Index>(i) * samples, samples),
                              &reference_mean_);
  }
  return total / n;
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
  Count(updates_);
  return last_train_;
}

training_stats_t UncertaintyServer::TakeStats(int64_t utime) {
  training_stats_t s{};
  s.utime = utime;
  {
    std::lock_guard<std::mutex> lock(counters_mutex_);
    s.run_id = config_.run_id.empty() ? last_run_id_ : config_.run_id;
  }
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
    std::lock_guard<std::mutex> lock(serve_mutex_);
    s.acceptance_rate = window_proposals_ > 0 ? static_cast<double>(window_accepted_) /
                                                    static_cast<double>(window_proposals_)
                                              : 0.0;
    window_accepted_ = window_proposals_ = 0;
  }
  s.bayes_reference_u_model = ReferenceModelUncertainty();
  return s;
}

}  // namespace bdrl::uncertainty
