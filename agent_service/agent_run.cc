#include "agent_service/agent_run.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <mutex>
#include <numeric>
#include <thread>
#include <vector>

#include "agent_service/env_adapters.h"
#include "agent_service/run_summary.h"
#include "bdrl/heartbeat_t.hpp"
#include "common/clock.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "common/run_identity.h"
#include "common/signals.h"
#include "uncertainty_service/uncertainty_client.h"

namespace bdrl::agent {
namespace {

// Publishes what the trainer produces; counts for the heartbeat.
class LcmObserver : public TrainerObserver {
 public:
  explicit LcmObserver(LcmBus& bus) : bus_(bus) {}
  void OnEpisode(const episode_summary_t& s, const episode_data_t* d) override {
    bus_.Publish("AGENT_EPISODE", s);
    if (d != nullptr) bus_.Publish("AGENT_EPISODE_DATA", *d);
    std::lock_guard<std::mutex> lock(mutex);
    last = s;
    if (!s.evaluation) {
      ++episodes;
      recent_success = 0.99 * recent_success + 0.01 * (s.success ? 1.0 : 0.0);
    }
  }
  void OnTrainStats(const training_stats_t& s) override { bus_.Publish("AGENT_TRAIN", s); }
  void OnEvaluation(const evaluation_result_t& r) override {
    bus_.Publish("AGENT_EVAL", r);
    spdlog::info("evaluation after {} episodes: success {:.1f} %, return {:.2f} +- {:.2f}",
                 r.episode, 100.0 * r.success_rate, r.mean_return, r.std_return);
  }
  std::mutex mutex;
  episode_summary_t last{};
  int64_t episodes = 0;
  double recent_success = 0.0;

 private:
  LcmBus& bus_;
};

// The agent's heartbeat, on a bus and a thread of its own: a long update phase must not silence
// it. Beats from construction until Stop() (or destruction).
class HeartbeatThread {
 public:
  HeartbeatThread(const std::string& url, const AgentOptions& o, LcmObserver& observer,
                  const uncertainty::BayesClient* bayes, const sim::SimClient& sim)
      : observer_(observer), bayes_(bayes), sim_(sim) {
    thread_ = std::thread([this, url, instance = o.task + " " + o.trainer.algorithm,
                           run_id = o.run_name] { Loop(url, instance, run_id); });
  }
  ~HeartbeatThread() { Stop(); }
  HeartbeatThread(const HeartbeatThread&) = delete;
  HeartbeatThread& operator=(const HeartbeatThread&) = delete;

  void SetError() { state_ = heartbeat_t::STATE_ERROR; }
  void Stop() {
    done_ = true;
    if (thread_.joinable()) thread_.join();
  }

 private:
  void Loop(const std::string& url, const std::string& instance, const std::string& run_id) {
    LcmBus bus(url);
    Heartbeat beat("bdrl-agent", instance, run_id);
    CounterSet counters;
    while (!done_) {
      const double now = MonotonicSeconds();
      if (beat.Due(now)) {
        Update(&beat, &counters);
        beat.Tick(bus, now, counters, 0.0);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));  // beat cadence, not a wait
    }
    beat.SetState(heartbeat_t::STATE_STOPPED, "stopped");
    beat.Tick(bus, MonotonicSeconds(), counters, 0.0);
  }

  void Update(Heartbeat* beat, CounterSet* counters) {
    std::lock_guard<std::mutex> lock(observer_.mutex);
    const int64_t degraded = bayes_ ? bayes_->degraded_steps() : 0;
    const bool warn = bayes_ && bayes_->degraded() && state_ == heartbeat_t::STATE_OK;
    beat->SetState(warn ? heartbeat_t::STATE_WARN : state_.load(),
                   warn ? "Bayes degraded: policy actions (" + std::to_string(degraded) + " steps)"
                        : "episode " + std::to_string(observer_.episodes));
    counters->Add("bayes_degraded_steps", degraded - counters->Get("bayes_degraded_steps"));
    counters->Add("episodes", observer_.episodes - counters->Get("episodes"));
    counters->Add("sim_retransmits", sim_.retransmits() - counters->Get("sim_retransmits"));
  }

  LcmObserver& observer_;
  const uncertainty::BayesClient* bayes_;
  const sim::SimClient& sim_;
  std::atomic<bool> done_{false};
  std::atomic<int8_t> state_{heartbeat_t::STATE_OK};
  std::thread thread_;
};

// runs/<run>/summary.json: the run's identity and numbers (run_summary.h).
void WriteSummary(const std::filesystem::path& path, const AgentOptions& o,
                  const std::string& config_yaml, const Trainer& t,
                  const evaluation_result_t& eval) {
  RunSummary s;
  s.run_name = o.run_name;
  s.task = o.task;
  s.algorithm = o.trainer.algorithm;
  s.bayes = o.trainer.bayes;
  s.seed = o.trainer.seed;
  s.config_fnv1a64 = Fnv1a64Hex(config_yaml);
  s.git_revision = GitRevision();
  s.episodes = t.episodes_done();
  s.env_steps = t.env_steps();
  s.grasped_episodes = t.grasped_episodes();
  SummarizeReturns(t.returns(), t.successes(), &s);
  s.eval_episodes = eval.num_episodes;
  s.eval_success = eval.success_rate;
  s.eval_return = eval.mean_return;
  s.wall_s = t.elapsed_s();
  s.env_steps_per_s = static_cast<double>(t.env_steps()) / std::max(1e-9, t.elapsed_s());
  WriteRunSummary(path.string(), s);
}

// A progress line in the agent's log every kProgressEvery training episodes.
constexpr int64_t kProgressEvery = 100;
void LogProgress(const Trainer& t) {
  const auto& r = t.returns();
  const auto& s = t.successes();
  const size_t n = r.size(), last = std::min<size_t>(kProgressEvery, n);
  double ret = 0, success = 0;
  for (size_t i = n - last; i < n; ++i) {
    ret += r[i] / static_cast<double>(last);
    success += s[i] / static_cast<double>(last);
  }
  spdlog::info(
      "episode {}: last {} training episodes success {:.1f} %, return {:.2f}; {:.0f} env "
      "steps/s",
      t.episodes_done(), last, 100.0 * success, ret,
      static_cast<double>(t.env_steps()) / std::max(1e-9, t.elapsed_s()));
}

// The Bayesian selector's client, or null without Bayes.
std::unique_ptr<uncertainty::BayesClient> MakeBayesClient(LcmBus& bus, const AgentOptions& o) {
  if (!o.trainer.bayes) return nullptr;
  if (!sim::WaitForHeartbeat(bus, "bdrl-uncertainty", 5.0)) {
    spdlog::warn(
        "no bdrl-uncertainty heartbeat within 5 s: running degraded (policy actions) "
        "until it answers");
  }
  if (o.bayes_lockstep) {
    return std::make_unique<uncertainty::BayesClient>(bus, o.run_name, o.bayes_lockstep_timeout_ms,
                                                      100, o.bayes_timeout_ms);
  }
  return std::make_unique<uncertainty::BayesClient>(
      bus, o.run_name, o.bayes_timeout_ms, std::max(1, o.bayes_timeout_ms / 2), o.bayes_timeout_ms);
}

// Trains to o.trainer.episodes (checkpoints on the way and at the end), evaluates, writes
// summary.json unless stopped by a signal, and prints the result line.
void Train(const AgentOptions& o, const std::filesystem::path& run_dir,
           const std::string& config_yaml, const std::string& checkpoint, Trainer& trainer) {
  int64_t next_checkpoint = trainer.episodes_done() + o.checkpoint_every;
  int64_t next_progress = trainer.episodes_done() + kProgressEvery;
  while (trainer.episodes_done() < o.trainer.episodes && !StopRequested()) {
    trainer.Train(1);
    if (trainer.episodes_done() >= next_progress) {
      LogProgress(trainer);
      next_progress += kProgressEvery;
    }
    if (o.checkpoint_every > 0 && trainer.episodes_done() >= next_checkpoint) {
      trainer.SaveCheckpoint(checkpoint);
      next_checkpoint += o.checkpoint_every;
    }
  }
  trainer.SaveCheckpoint(checkpoint);
  const auto r = trainer.Evaluate(o.trainer.eval_episodes);
  if (!StopRequested()) WriteSummary(run_dir / "summary.json", o, config_yaml, trainer, r);
  std::printf(
      "%s: %lld episodes, %lld env steps; final evaluation success %.1f %% over %d "
      "episodes, return %.2f; run folder %s\n",
      o.run_name.c_str(), static_cast<long long>(trainer.episodes_done()),
      static_cast<long long>(trainer.env_steps()), 100.0 * r.success_rate, o.trainer.eval_episodes,
      r.mean_return, run_dir.c_str());
}

// The run's work (evaluation only, or training); returns the exit code.
int Work(const AgentOptions& o, const AgentRunOptions& run, const std::filesystem::path& run_dir,
         const std::string& config_yaml, Trainer& trainer, HeartbeatThread& beat) {
  const std::string checkpoint = (run_dir / "checkpoint.bnn").string();
  try {
    if (run.eval > 0) {
      const auto r = trainer.Evaluate(run.eval);
      std::printf("%s: %d deterministic episodes, success %.1f %%, return %.2f\n",
                  o.run_name.c_str(), run.eval, 100.0 * r.success_rate, r.mean_return);
    } else {
      Train(o, run_dir, config_yaml, checkpoint, trainer);
    }
    if (o.trainer.critic_gate != "off") {
      spdlog::info("critic gate ({}): the critic overruled {} Bayesian actions",
                   o.trainer.critic_gate, trainer.gated_steps());
    }
  } catch (const sim::SimTimeoutError& e) {
    beat.SetError();
    spdlog::error("{} (the partial episode was discarded)", e.what());
    trainer.SaveCheckpoint(checkpoint);
    return 3;
  } catch (const std::exception& e) {
    spdlog::error("bdrl-agent: {}", e.what());
    return 1;
  }
  return 0;
}

}  // namespace

int RunAgent(AgentOptions& o, const ConfigSchema& schema, const AgentRunOptions& run) {
  const sim::TaskId task = RequireTask(o.task);
  if (o.run_name.empty()) {
    o.run_name = MakeRunName(o.task, o.trainer.algorithm, o.trainer.bayes, o.trainer.seed,
                             RunStamp(std::time(nullptr)));
  }
  o.trainer.run_id = o.run_name;
  const std::filesystem::path run_dir = std::filesystem::path(o.runs_dir) / o.run_name;
  std::filesystem::create_directories(run_dir);
  const std::string config_yaml = schema.ToYaml();
  WriteFileAtomically((run_dir / "config.yaml").string(), config_yaml);

  LcmBus bus(run.url);
  if (!sim::WaitForHeartbeat(bus, "bdrl-sim", 10.0)) {
    spdlog::error("no bdrl-sim heartbeat on {} within 10 s: start bdrl-sim --task {} first",
                  bus.url(), o.task);
    return 1;
  }
  std::vector<int> ids(static_cast<size_t>(o.envs));
  std::iota(ids.begin(), ids.end(), o.env_id_offset);
  LcmVectorEnv env(bus, o.run_name, task, ids, {o.sim_timeout_ms, o.sim_attempts});
  const VectorEnvSpec& spec = env.spec();
  AlgorithmPair algo = MakeAlgorithm(o, spec.obs_dim + spec.goal_dim, spec.action_dim);
  LcmObserver observer(bus);
  Trainer trainer(o.trainer, env, std::move(algo.off_policy), std::move(algo.on_policy), &observer);
  const std::unique_ptr<uncertainty::BayesClient> bayes = MakeBayesClient(bus, o);
  if (bayes) trainer.set_action_selector(bayes.get());
  if (!run.resume.empty()) {
    trainer.LoadCheckpoint(run.resume + "/checkpoint.bnn");
    spdlog::info("resumed {} at episode {}", run.resume, trainer.episodes_done());
  }
  HeartbeatThread beat(run.url, o, observer, bayes.get(), env.client());
  const int rc = Work(o, run, run_dir, config_yaml, trainer, beat);
  beat.Stop();
  return rc;
}

}  // namespace bdrl::agent
