// bdrl-agent: trains DDPG, TD3, SAC or PPO on a Fetch task served by bdrl-sim processes over
// LCM. A thin shell: configuration, the run folder, LCM publishing and the heartbeat around
// the Trainer library.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <numeric>
#include <thread>

#include "agent_service/agent_options.h"
#include "agent_service/env_adapters.h"
#include "agent_service/run_schema.h"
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

struct Cli {
  std::string config, resume, url;
  std::vector<std::string> sets;
  int eval = 0;
  bool print_config = false;
};

AgentOptions BuildOptions(const Cli& cli, const FlatConfig& shortcuts, ConfigSchema* schema,
                          AgentOptions* options, const uncertainty::UncertaintyOptions& u) {
  FlatConfig flat;
  if (!cli.resume.empty()) flat = LoadConfigFile(cli.resume + "/config.yaml");
  if (!cli.config.empty()) {
    for (const auto& [k, v] : LoadConfigFile(cli.config)) flat[k] = v;
  }
  for (const auto& [k, v] : shortcuts) flat[k] = v;
  for (const auto& s : cli.sets) ApplyOverride(s, &flat);
  schema->Apply(flat);
  ValidateRunOptions(*options, u);
  return *options;
}

int Run(AgentOptions& o, ConfigSchema& schema, const Cli& cli) {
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
  const std::string checkpoint = (run_dir / "checkpoint.bnn").string();

  LcmBus bus(cli.url);
  if (!sim::WaitForHeartbeat(bus, "bdrl-sim", 10.0)) {
    spdlog::error("no bdrl-sim heartbeat on {} within 10 s: start bdrl-sim --task {} first",
                  bus.url(), o.task);
    return 1;
  }
  std::vector<int> ids(static_cast<size_t>(o.envs));
  std::iota(ids.begin(), ids.end(), o.env_id_offset);
  sim::SimClientOptions sim_options{o.sim_timeout_ms, o.sim_attempts};
  LcmVectorEnv env(bus, o.run_name, task, ids, sim_options);
  const VectorEnvSpec& spec = env.spec();
  AlgorithmPair algo = MakeAlgorithm(o, spec.obs_dim + spec.goal_dim, spec.action_dim);
  LcmObserver observer(bus);
  Trainer trainer(o.trainer, env, std::move(algo.off_policy), std::move(algo.on_policy), &observer);
  std::unique_ptr<uncertainty::BayesClient> bayes;
  if (o.trainer.bayes) {
    if (!sim::WaitForHeartbeat(bus, "bdrl-uncertainty", 5.0)) {
      spdlog::warn(
          "no bdrl-uncertainty heartbeat within 5 s: running degraded (policy actions) "
          "until it answers");
    }
    if (o.bayes_lockstep) {
      bayes = std::make_unique<uncertainty::BayesClient>(
          bus, o.run_name, o.bayes_lockstep_timeout_ms, 100, o.bayes_timeout_ms);
    } else {
      bayes = std::make_unique<uncertainty::BayesClient>(bus, o.run_name, o.bayes_timeout_ms,
                                                         std::max(1, o.bayes_timeout_ms / 2),
                                                         o.bayes_timeout_ms);
    }
    trainer.set_action_selector(bayes.get());
  }
  if (!cli.resume.empty()) {
    trainer.LoadCheckpoint(cli.resume + "/checkpoint.bnn");
    spdlog::info("resumed {} at episode {}", cli.resume, trainer.episodes_done());
  }

  // The heartbeat has its own bus and thread: a long update phase must not silence it.
  std::atomic<bool> done{false};
  std::atomic<int8_t> state{heartbeat_t::STATE_OK};
  std::thread beat_thread([&] {
    LcmBus beat_bus(cli.url);
    Heartbeat beat("bdrl-agent", o.task + " " + o.trainer.algorithm, o.run_name);
    CounterSet counters;
    while (!done) {
      const double now = MonotonicSeconds();
      if (beat.Due(now)) {
        std::lock_guard<std::mutex> lock(observer.mutex);
        const int64_t degraded = bayes ? bayes->degraded_steps() : 0;
        const bool warn = bayes && bayes->degraded() && state == heartbeat_t::STATE_OK;
        beat.SetState(
            warn ? heartbeat_t::STATE_WARN : state.load(),
            warn ? "Bayes degraded: policy actions (" + std::to_string(degraded) + " steps)"
                 : "episode " + std::to_string(observer.episodes));
        counters.Add("bayes_degraded_steps", degraded - counters.Get("bayes_degraded_steps"));
        counters.Add("episodes", observer.episodes - counters.Get("episodes"));
        counters.Add("sim_retransmits",
                     env.client().retransmits() - counters.Get("sim_retransmits"));
        beat.Tick(beat_bus, now, counters, 0.0);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));  // beat cadence, not a wait
    }
    beat.SetState(heartbeat_t::STATE_STOPPED, "stopped");
    beat.Tick(beat_bus, MonotonicSeconds(), counters, 0.0);
  });
  int rc = 0;
  try {
    if (cli.eval > 0) {
      const auto r = trainer.Evaluate(cli.eval);
      std::printf("%s: %d deterministic episodes, success %.1f %%, return %.2f\n",
                  o.run_name.c_str(), cli.eval, 100.0 * r.success_rate, r.mean_return);
    } else {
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
      if (!StopRequested()) {
        WriteSummary(run_dir / "summary.json", o, config_yaml, trainer, r);
      }
      std::printf(
          "%s: %lld episodes, %lld env steps; final evaluation success %.1f %% over %d "
          "episodes, return %.2f; run folder %s\n",
          o.run_name.c_str(), static_cast<long long>(trainer.episodes_done()),
          static_cast<long long>(trainer.env_steps()), 100.0 * r.success_rate,
          o.trainer.eval_episodes, r.mean_return, run_dir.c_str());
    }
    if (o.trainer.critic_gate != "off") {
      spdlog::info("critic gate ({}): the critic overruled {} Bayesian actions",
                   o.trainer.critic_gate, trainer.gated_steps());
    }
  } catch (const sim::SimTimeoutError& e) {
    state = heartbeat_t::STATE_ERROR;
    spdlog::error("{} (the partial episode was discarded)", e.what());
    trainer.SaveCheckpoint(checkpoint);
    rc = 3;
  } catch (const std::exception& e) {
    spdlog::error("bdrl-agent: {}", e.what());
    rc = 1;
  }
  done = true;
  beat_thread.join();
  return rc;
}

}  // namespace
}  // namespace bdrl::agent

int main(int argc, char** argv) {
  using namespace bdrl::agent;
  using bdrl::ApplyOverride, bdrl::ConfigError, bdrl::ConfigSchema, bdrl::FlatConfig,
      bdrl::LoadConfigFile;
  CLI::App app{"bdrl-agent: DDPG, TD3, SAC and PPO with HER on the Fetch tasks, over LCM"};
  Cli cli;
  FlatConfig shortcuts;
  std::string task, algo, bayes;
  int64_t seed = 0, episodes = -1;
  int envs = 0;
  app.add_option("--config", cli.config, "YAML config file (configs/)");
  app.add_option("--set", cli.sets, "override key=value (repeatable)");
  app.add_option("--task", task, "shortcut for task=");
  app.add_option("--algo", algo, "shortcut for algorithm=");
  app.add_option("--bayes", bayes, "on|off, shortcut for bayes=");
  app.add_option("--seed", seed, "shortcut for seed=");
  app.add_option("--episodes", episodes, "shortcut for episodes=");
  app.add_option("--envs", envs, "shortcut for envs=");
  app.add_option("--resume", cli.resume, "run folder to continue from its checkpoint");
  app.add_option("--eval", cli.eval, "only run N deterministic episodes (with --resume)");
  app.add_option("--lcm-url", cli.url, "LCM URL (default: $LCM_DEFAULT_URL)");
  app.add_flag("--print-config", cli.print_config, "print the effective config and exit");
  CLI11_PARSE(app, argc, argv);
  if (!task.empty()) shortcuts["task"] = task;
  if (!algo.empty()) shortcuts["algorithm"] = algo;
  if (!bayes.empty()) shortcuts["bayes"] = bayes;
  if (seed != 0) shortcuts["seed"] = std::to_string(seed);
  if (episodes >= 0) shortcuts["episodes"] = std::to_string(episodes);
  if (envs > 0) shortcuts["envs"] = std::to_string(envs);

  AgentOptions options;
  bdrl::uncertainty::UncertaintyOptions uncertainty;  // only written to the run's config.yaml
  ConfigSchema schema = MakeRunSchema(&options, &uncertainty);
  try {
    BuildOptions(cli, shortcuts, &schema, &options, uncertainty);
    if (cli.print_config) {
      std::printf("%s", schema.ToYaml().c_str());
      return 0;
    }
    bdrl::InstallStopHandlers();
    return Run(options, schema, cli);
  } catch (const ConfigError& e) {
    spdlog::error("config: {}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("bdrl-agent: {}", e.what());
    return 1;
  }
}
