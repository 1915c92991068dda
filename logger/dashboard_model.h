// What bdrl-dashboard shows, with no LCM and no ncurses: fed decoded messages (or raw bytes
// with their channel) and an explicit clock, so tests drive it directly.
//
// Services: one row per (service, instance) from HEARTBEAT; stale when nothing came for 3
// beat periods (heartbeat_t.period_s); a new pid on a row counts as a restart. Errors: the sum of
// the counters whose names look like errors (IsErrorCounter). Runs: every run id seen on any
// message, in order of appearance; per run the AGENT_EPISODE curve (training episodes only), the
// three mean uncertainties, training losses (AGENT_TRAIN, BAYES_TRAIN), the last AGENT_EVAL and the
// newest RENDER_VIDEO.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "bdrl/episode_summary_t.hpp"
#include "bdrl/evaluation_result_t.hpp"
#include "bdrl/heartbeat_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "bdrl/video_t.hpp"

namespace bdrl::logger {

struct DashboardOptions {
  int moving_average_window = 20;  // episodes in the smoothed return
  int success_window = 100;        // episodes in the success rate
  int64_t target_episodes = 0;     // for the ETA; 0: unknown (ETA blank)
  std::string run_filter;          // show only this run; "" shows all
  double stale_beats = 3.0;        // missed beats before a service is stale
};

struct ServiceHealth {
  std::string service, instance, run_id, message;
  int32_t pid = 0;
  int8_t state = heartbeat_t::STATE_INVALID;
  double rate_hz = 0, period_s = 1, uptime_s = 0;
  double last_seen_s = 0;  // model clock of the last beat
  double age_s = 0;        // now - last_seen_s (filled by Services())
  bool stale = false;      // filled by Services()
  int64_t errors = 0;      // sum of error counters
  // Times this row's process was replaced: beats of another pid after the first (a service
  // restarted by bdrl-launch, or started again by hand).
  int64_t restarts = 0;
  std::vector<std::pair<std::string, int64_t>> nonzero_errors;
};

struct RunState {
  std::string run_id, task, algorithm;
  bool bayes = false;
  int64_t seed = 0;
  int64_t episodes = 0;  // highest training episode index + 1
  int64_t env_steps = 0;
  double wall_time_s = 0;       // seconds since the run started (latest episode)
  double episode_seen_s = -1;   // the model's clock when the latest episode came (-1: none)
  std::vector<double> returns;  // training episodes, in arrival order
  std::vector<bool> successes;
  std::vector<double> u_model, u_aleatoric, u_reward, bayes_fraction;
  std::vector<double> actor_loss, critic_loss, bayes_action_loss, bayes_return_loss;
  std::optional<training_stats_t> agent_train, bayes_train;
  std::optional<evaluation_result_t> last_eval;
  // (training episodes done, mean return) of every evaluation, for the plot's points.
  std::vector<std::pair<int64_t, double>> evals;
  std::optional<video_t> last_video;
  // (timeline, record) of the numbered episodes counted: the agent re-sends a record a logger
  // lacks on the same channel, and the dashboard must not count it twice.
  std::set<std::pair<int64_t, int64_t>> records_seen;
};

// True for names like decode_error, bad_action, not_reset, stale_seq, oversized, timeouts.
bool IsErrorCounter(const std::string& name);
// Mean of the last `window` values (all when fewer); 0 when empty.
double TrailingMean(const std::vector<double>& values, int window);
// The moving average series: element i is the mean of values[max(0, i-window+1) .. i].
std::vector<double> MovingAverage(const std::vector<double>& values, int window);

class DashboardModel {
 public:
  explicit DashboardModel(DashboardOptions options = {});

  void OnHeartbeat(const heartbeat_t& beat, double now_s);
  void OnEpisode(const episode_summary_t& episode, double now_s = 0.0);
  void OnTraining(const std::string& channel, const training_stats_t& stats);
  void OnEvaluation(const evaluation_result_t& evaluation);
  void OnVideo(const video_t& video);
  // Decodes by channel and dispatches; other channels are ignored. Returns false (and
  // counts a decode error) when the bytes do not decode as the channel's type.
  bool Feed(const std::string& channel, const void* data, size_t size, double now_s);

  // Services of the selected run and shared ones (run id ""), by service then instance.
  std::vector<ServiceHealth> Services(double now_s) const;
  const std::vector<std::string>& run_ids() const { return run_order_; }
  // The selected run (the first one seen until switched), nullptr before any.
  const RunState* current_run() const;
  int current_run_index() const { return current_; }
  void SelectNextRun();
  bool SelectRun(const std::string& run_id);

  // Success rate of the last success_window training episodes; nullopt before any.
  std::optional<double> SuccessRate(const RunState& run) const;
  double SmoothedReturn(const RunState& run) const;
  // env steps per second (agent's figure, else env_steps / wall time).
  double EnvStepsPerSecond(const RunState& run) const;
  // Seconds since the run's latest episode while its bdrl-agent beats and has not stopped: the
  // time a stall has lasted so far. nullopt for a run without a live agent.
  std::optional<double> SilenceSeconds(const RunState& run, double now_s) const;
  // The run's time so far: the latest episode's, plus the silence since while its agent lives.
  double ElapsedSeconds(const RunState& run, double now_s) const;
  // Seconds left to target_episodes at the run's average pace (over ElapsedSeconds, so it grows
  // during a stall); nullopt when unknown.
  std::optional<double> EtaSeconds(const RunState& run, double now_s) const;

  const DashboardOptions& options() const { return options_; }
  int64_t decode_errors() const { return decode_errors_; }
  int64_t messages() const { return messages_; }

 private:
  RunState* RunFor(const std::string& run_id);  // creates it; nullptr when filtered out

  DashboardOptions options_;
  std::map<std::pair<std::string, std::string>, ServiceHealth> services_;
  std::map<std::string, RunState> runs_;
  std::vector<std::string> run_order_;
  int current_ = -1;
  int64_t decode_errors_ = 0;
  int64_t messages_ = 0;
};

}  // namespace bdrl::logger
