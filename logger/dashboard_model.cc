#include "logger/dashboard_model.h"

#include <algorithm>
#include <limits>
#include <numeric>

#include "common/heartbeat.h"
#include "lcmtypes/lcm_validate.h"
#include "logger/run_filter.h"

namespace bdrl::logger {
namespace {

constexpr size_t kMaxSeries = 1000000;  // points kept per series (about 8 MB)

void Append(std::vector<double>* series, double value) {
  if (series->size() >= kMaxSeries) series->erase(series->begin());
  series->push_back(value);
}

// Validates against the type's layout, then decodes: the dashboard replays logs from disk too.
template <typename Msg>
bool Decode(const void* data, size_t size, Msg* msg) {
  return DecodeLcm(data, size, msg).ok();
}

}  // namespace

bool IsErrorCounter(const std::string& name) {
  static const char* const kPatterns[] = {"error",   "bad_", "not_reset", "stale",   "oversized",
                                          "timeout", "drop", "fail",      "invalid", "degraded"};
  for (const char* pattern : kPatterns) {
    if (name.find(pattern) != std::string::npos) return true;
  }
  return false;
}

double TrailingMean(const std::vector<double>& values, int window) {
  if (values.empty() || window <= 0) return 0.0;
  const size_t n = std::min(values.size(), static_cast<size_t>(window));
  return std::accumulate(values.end() - static_cast<std::ptrdiff_t>(n), values.end(), 0.0) /
         static_cast<double>(n);
}

std::vector<double> MovingAverage(const std::vector<double>& values, int window) {
  std::vector<double> out(values.size());
  const size_t w = static_cast<size_t>(std::max(window, 1));
  double sum = 0;
  for (size_t i = 0; i < values.size(); ++i) {
    sum += values[i];
    if (i >= w) sum -= values[i - w];
    out[i] = sum / static_cast<double>(std::min(i + 1, w));
  }
  return out;
}

DashboardModel::DashboardModel(DashboardOptions options) : options_(std::move(options)) {}

RunState* DashboardModel::RunFor(const std::string& run_id) {
  if (run_id.empty()) return nullptr;
  if (!options_.run_filter.empty() && run_id != options_.run_filter) return nullptr;
  auto [it, inserted] = runs_.try_emplace(run_id);
  if (inserted) {
    it->second.run_id = run_id;
    run_order_.push_back(run_id);
    if (current_ < 0) current_ = 0;
  }
  return &it->second;
}

void DashboardModel::OnHeartbeat(const heartbeat_t& beat, double now_s) {
  if (!beat.run_id.empty() && RunFor(beat.run_id) == nullptr) return;  // another run
  ServiceHealth& health = services_[{beat.service, beat.instance}];
  health.service = beat.service;
  health.instance = beat.instance;
  health.run_id = beat.run_id;
  health.message = beat.message;
  if (health.pid != 0 && beat.pid != health.pid) ++health.restarts;
  health.pid = beat.pid;
  health.state = beat.state;
  health.rate_hz = beat.rate_hz;
  health.period_s = beat.period_s > 0 ? beat.period_s : 1.0;
  health.uptime_s = beat.uptime_s;
  health.last_seen_s = now_s;
  health.errors = 0;
  health.nonzero_errors.clear();
  const size_t n = std::min(beat.counter_names.size(), beat.counter_values.size());
  for (size_t i = 0; i < n; ++i) {
    if (!IsErrorCounter(beat.counter_names[i])) continue;
    // Counters come off the network: a negative or huge value must not overflow the sum.
    const int64_t value = std::max<int64_t>(beat.counter_values[i], 0);
    health.errors = value > std::numeric_limits<int64_t>::max() - health.errors
                        ? std::numeric_limits<int64_t>::max()
                        : health.errors + value;
    if (beat.counter_values[i] != 0) {
      health.nonzero_errors.emplace_back(beat.counter_names[i], beat.counter_values[i]);
    }
  }
}

void DashboardModel::OnEpisode(const episode_summary_t& e, double now_s) {
  RunState* run = RunFor(e.run_id);
  if (run == nullptr) return;
  if (e.timeline != 0 && !run->records_seen.insert({e.timeline, e.record}).second) return;
  run->episode_seen_s = now_s;
  run->task = e.task;
  run->algorithm = e.algorithm;
  run->bayes = e.bayes;
  run->seed = e.seed;
  run->wall_time_s = std::max(run->wall_time_s, e.wall_time_s);
  run->env_steps = std::max(run->env_steps, e.env_steps);
  if (e.evaluation) return;
  run->episodes = std::max(run->episodes, e.episode + 1);
  Append(&run->returns, e.episode_return);
  if (run->successes.size() >= kMaxSeries) run->successes.erase(run->successes.begin());
  run->successes.push_back(e.success);
  Append(&run->u_model, e.mean_u_model);
  Append(&run->u_aleatoric, e.mean_u_aleatoric);
  Append(&run->u_reward, e.mean_u_reward);
  Append(&run->bayes_fraction, e.bayes_action_fraction);
}

void DashboardModel::OnTraining(const std::string& channel, const training_stats_t& s) {
  RunState* run = RunFor(s.run_id);
  if (run == nullptr) return;
  if (channel == kBayesTrainChannel || s.source == "uncertainty") {
    run->bayes_train = s;
    Append(&run->bayes_action_loss, s.bayes_action_loss);
    Append(&run->bayes_return_loss, s.bayes_return_loss);
  } else {
    run->agent_train = s;
    run->env_steps = std::max(run->env_steps, s.env_steps);
    Append(&run->actor_loss, s.actor_loss);
    Append(&run->critic_loss, s.critic_loss);
  }
}

void DashboardModel::OnEvaluation(const evaluation_result_t& evaluation) {
  if (RunState* run = RunFor(evaluation.run_id)) {
    run->last_eval = evaluation;
    if (run->evals.size() >= kMaxSeries) run->evals.erase(run->evals.begin());
    run->evals.emplace_back(evaluation.episode, evaluation.mean_return);
  }
}

void DashboardModel::OnVideo(const video_t& video) {
  if (RunState* run = RunFor(video.run_id)) run->last_video = video;
}

bool DashboardModel::Feed(const std::string& channel, const void* data, size_t size, double now_s) {
  bool ok = true;
  if (channel == kHeartbeatChannel) {
    heartbeat_t beat;
    if ((ok = Decode(data, size, &beat))) OnHeartbeat(beat, now_s);
  } else if (channel == kEpisodeChannel) {
    episode_summary_t episode;
    if ((ok = Decode(data, size, &episode))) OnEpisode(episode, now_s);
  } else if (channel == kAgentTrainChannel || channel == kBayesTrainChannel) {
    training_stats_t stats;
    if ((ok = Decode(data, size, &stats))) OnTraining(channel, stats);
  } else if (channel == kEvalChannel) {
    evaluation_result_t evaluation;
    if ((ok = Decode(data, size, &evaluation))) OnEvaluation(evaluation);
  } else if (channel == kVideoChannel) {
    video_t video;
    if ((ok = Decode(data, size, &video))) OnVideo(video);
  } else {
    return true;
  }
  ++messages_;
  if (!ok) ++decode_errors_;
  return ok;
}

std::vector<ServiceHealth> DashboardModel::Services(double now_s) const {
  const RunState* run = current_run();
  std::vector<ServiceHealth> rows;
  for (const auto& [key, health] : services_) {
    if (run != nullptr && !health.run_id.empty() && health.run_id != run->run_id) continue;
    ServiceHealth row = health;
    row.age_s = now_s - row.last_seen_s;
    row.stale =
        row.state != heartbeat_t::STATE_STOPPED && row.age_s > options_.stale_beats * row.period_s;
    rows.push_back(std::move(row));
  }
  return rows;
}

const RunState* DashboardModel::current_run() const {
  if (current_ < 0) return nullptr;
  return &runs_.at(run_order_[static_cast<size_t>(current_)]);
}

void DashboardModel::SelectNextRun() {
  if (run_order_.empty()) return;
  current_ = (current_ + 1) % static_cast<int>(run_order_.size());
}

bool DashboardModel::SelectRun(const std::string& run_id) {
  const auto it = std::find(run_order_.begin(), run_order_.end(), run_id);
  if (it == run_order_.end()) return false;
  current_ = static_cast<int>(it - run_order_.begin());
  return true;
}

std::optional<double> DashboardModel::SuccessRate(const RunState& run) const {
  if (run.successes.empty()) return std::nullopt;
  const size_t n = std::min(run.successes.size(), static_cast<size_t>(options_.success_window));
  const auto successes =
      std::count(run.successes.end() - static_cast<std::ptrdiff_t>(n), run.successes.end(), true);
  return static_cast<double>(successes) / static_cast<double>(n);
}

double DashboardModel::SmoothedReturn(const RunState& run) const {
  return TrailingMean(run.returns, options_.moving_average_window);
}

double DashboardModel::EnvStepsPerSecond(const RunState& run) const {
  if (run.agent_train && run.agent_train->env_steps_per_s > 0) {
    return run.agent_train->env_steps_per_s;
  }
  return run.wall_time_s > 0 ? static_cast<double>(run.env_steps) / run.wall_time_s : 0.0;
}

std::optional<double> DashboardModel::SilenceSeconds(const RunState& run, double now_s) const {
  if (run.episode_seen_s < 0) return std::nullopt;
  for (const auto& [key, health] : services_) {
    if (health.service == "bdrl-agent" && health.run_id == run.run_id &&
        health.state != heartbeat_t::STATE_STOPPED) {
      return std::max(now_s - run.episode_seen_s, 0.0);
    }
  }
  return std::nullopt;
}

double DashboardModel::ElapsedSeconds(const RunState& run, double now_s) const {
  return run.wall_time_s + SilenceSeconds(run, now_s).value_or(0.0);
}

std::optional<double> DashboardModel::EtaSeconds(const RunState& run, double now_s) const {
  const double elapsed = ElapsedSeconds(run, now_s);
  if (options_.target_episodes <= 0 || run.episodes <= 0 || elapsed <= 0) return std::nullopt;
  const int64_t left = std::max<int64_t>(options_.target_episodes - run.episodes, 0);
  return static_cast<double>(left) * elapsed / static_cast<double>(run.episodes);
}

}  // namespace bdrl::logger
