// bdrl-experiment: the agent's Trainer on in-process FetchEnvs (no LCM, no sim process), for
// hyperparameter sweeps and diagnosis. Same config keys as bdrl-agent. Every --report episodes
// it prints training success and return, and, for the object tasks, what the behaviour looks
// like: how often the object moved more than 2 cm and how close the gripper came to it. With
// --checkpoint it only evaluates a saved agent with the same diagnostics.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "agent_service/agent_options.h"
#include "agent_service/env_adapters.h"
#include "agent_service/run_schema.h"
#include "common/clock.h"
#include "sim_service/scripted_push.h"

namespace bdrl::agent {
namespace {

// Behaviour statistics over a window of episodes (object tasks: obs[3..5] is the object,
// obs[6..8] the object relative to the gripper; docs/tasks.md).
class Diagnostics : public TrainerObserver {
 public:
  struct Window {
    int episodes = 0, successes = 0, moved = 0, with_data = 0;
    double return_sum = 0.0, closest_sum = 0.0, grip_goal_sum = 0.0, travel_sum = 0.0;
    double grip_end[3] = {0.0, 0.0, 0.0};
  };

  Diagnostics(bool has_object, int report_every, double start_s)
      : has_object_(has_object), report_every_(report_every), start_s_(start_s) {}

  void OnEpisode(const episode_summary_t& s, const episode_data_t* d) override {
    Window& w = s.evaluation ? eval_ : train_;
    ++w.episodes;
    w.successes += s.success ? 1 : 0;
    w.return_sum += s.episode_return;
    if (has_object_ && d != nullptr) Behaviour(*d, &w);
    if (!s.evaluation) {
      ++train_episodes_;
      if (report_every_ > 0 && train_episodes_ % report_every_ == 0) Report("train", &train_);
    }
  }
  void OnTrainStats(const training_stats_t& s) override { last_stats_ = s; }
  void OnEvaluation(const evaluation_result_t&) override { Report("eval ", &eval_); }

  void Behaviour(const episode_data_t& d, Window* w) const {
    const auto& ag = d.achieved_goal;
    double moved = 0.0;
    for (int k = 0; k < 3; ++k) moved += std::pow(ag.back()[k] - ag.front()[k], 2);
    w->moved += std::sqrt(moved) > 0.02 ? 1 : 0;
    double closest = 1e9;
    for (const auto& o : d.observation) {
      closest = std::min(
          closest, std::sqrt(double{o[6]} * o[6] + double{o[7]} * o[7] + double{o[8]} * o[8]));
    }
    w->closest_sum += closest;
    // Where the gripper ends: at the goal means it ignores the object; travel is its path.
    const auto& last = d.observation.back();
    double to_goal = 0.0, travel = 0.0;
    for (int k = 0; k < 3; ++k) to_goal += std::pow(double{last[k]} - d.desired_goal[k], 2);
    for (size_t t = 1; t < d.observation.size(); ++t) {
      double step = 0.0;
      for (int k = 0; k < 3; ++k)
        step += std::pow(double{d.observation[t][k]} - d.observation[t - 1][k], 2);
      travel += std::sqrt(step);
    }
    w->grip_goal_sum += std::sqrt(to_goal);
    for (int k = 0; k < 3; ++k) w->grip_end[k] += last[k];
    w->travel_sum += travel;
    ++w->with_data;
  }

  void Report(const char* what, Window* w) {
    if (w->episodes == 0) return;
    std::printf("%s ep %6lld  success %5.1f %%  return %6.2f", what,
                static_cast<long long>(train_episodes_), 100.0 * w->successes / w->episodes,
                w->return_sum / w->episodes);
    if (w->with_data > 0) {
      const double n = w->with_data;
      std::printf("  moved %5.1f %%  closest %.3f m  grip-goal %.3f m  travel %.2f m",
                  100.0 * w->moved / n, w->closest_sum / n, w->grip_goal_sum / n,
                  w->travel_sum / n);
      std::printf("  end (%.2f %.2f %.2f)", w->grip_end[0] / n, w->grip_end[1] / n,
                  w->grip_end[2] / n);
    }
    std::printf("  Q %7.2f  critic %.4f  alpha %.4f  entropy %6.2f  %.0f s\n", last_stats_.mean_q,
                last_stats_.critic_loss, last_stats_.alpha, last_stats_.entropy,
                MonotonicSeconds() - start_s_);
    std::fflush(stdout);
    *w = Window{};
  }

 private:
  bool has_object_;
  int report_every_;
  double start_s_;
  int64_t train_episodes_ = 0;
  Window train_, eval_;
  training_stats_t last_stats_{};
};

// A scripted FetchPush episode (ScriptedPush), each action replaced by a uniform random one
// with probability `noise`: demonstrations for the diagnosis "can the learner use good data?".
rl::Episode PushDemonstration(sim::FetchEnv& env, uint64_t seed, double noise, std::mt19937_64& rng,
                              bool* success) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), coin(0.0, 1.0);
  sim::ScriptedPush script;
  env.Reset(seed);
  rl::Episode e;
  e.num_steps = sim::kMaxEpisodeSteps;
  const auto record = [&] {
    e.obs.insert(e.obs.end(), env.observation().begin(), env.observation().end());
    e.achieved.insert(e.achieved.end(), env.achieved_goal().begin(), env.achieved_goal().end());
  };
  e.goal.assign(env.desired_goal().begin(), env.desired_goal().end());
  record();
  sim::StepResult r{};
  for (int t = 0; t < sim::kMaxEpisodeSteps; ++t) {
    auto a = script(env.observation().data(), env.desired_goal().data());
    if (coin(rng) < noise) {
      for (auto& v : a) v = u(rng);
    }
    r = env.Step(a.data());
    e.action.insert(e.action.end(), a.begin(), a.end());
    record();
  }
  *success = r.success;
  return e;
}

}  // namespace
}  // namespace bdrl::agent

int main(int argc, char** argv) {
  using namespace bdrl::agent;
  using bdrl::ApplyOverride, bdrl::ConfigError, bdrl::ConfigSchema, bdrl::FlatConfig,
      bdrl::LoadConfigFile;
  CLI::App app{"bdrl-experiment: bdrl-agent's trainer on in-process Fetch envs, with diagnostics"};
  std::string config, checkpoint;
  std::vector<std::string> sets;
  int report = 100, eval = 0, demos = 0;
  double demo_noise = 0.3;
  app.add_option("--config", config, "YAML config file (configs/)");
  app.add_option("--set", sets, "override key=value (repeatable)");
  app.add_option("--report", report, "training episodes per progress line");
  app.add_option("--checkpoint", checkpoint, "evaluate this checkpoint.bnn only");
  app.add_option("--eval", eval, "deterministic episodes for --checkpoint");
  app.add_option("--demo-episodes", demos, "FetchPush only: scripted episodes stored first");
  app.add_option("--demo-noise", demo_noise, "probability of a random action in a demonstration");
  CLI11_PARSE(app, argc, argv);
  AgentOptions o;
  // A run's config.yaml holds uncertainty.* too; accepted (and checked), unused in process.
  bdrl::uncertainty::UncertaintyOptions uncertainty;
  ConfigSchema schema = MakeRunSchema(&o, &uncertainty);
  try {
    FlatConfig flat;
    if (!config.empty()) flat = LoadConfigFile(config);
    for (const auto& s : sets) ApplyOverride(s, &flat);
    schema.Apply(flat);
    ValidateRunOptions(o, uncertainty);
    const bdrl::sim::TaskId task = RequireTask(o.task);
    FetchVectorEnv env(task, o.envs);
    const VectorEnvSpec& spec = env.spec();
    AlgorithmPair algo = MakeAlgorithm(o, spec.obs_dim + spec.goal_dim, spec.action_dim);
    Diagnostics diag(bdrl::sim::GetTaskParams(task).has_object, report, bdrl::MonotonicSeconds());
    o.trainer.run_id = "experiment";
    o.trainer.eval_data = true;
    Trainer trainer(o.trainer, env, std::move(algo.off_policy), std::move(algo.on_policy), &diag);
    if (!checkpoint.empty()) {
      trainer.LoadCheckpoint(checkpoint);
      const auto r = trainer.Evaluate(std::max(eval, 1));
      std::printf("checkpoint %s: success %.1f %%, return %.2f\n", checkpoint.c_str(),
                  100.0 * r.success_rate, r.mean_return);
      return 0;
    }
    if (demos > 0) {
      if (task != bdrl::sim::TaskId::kPush) throw ConfigError("--demo-episodes needs FetchPush");
      bdrl::sim::FetchEnv demo_env(task);
      std::mt19937_64 rng(static_cast<uint64_t>(o.trainer.seed) + 99);
      int successes = 0;
      for (int i = 0; i < demos; ++i) {
        bool success = false;
        const bdrl::rl::Episode e = PushDemonstration(
            demo_env, (uint64_t{1} << 41) + static_cast<uint64_t>(i), demo_noise, rng, &success);
        trainer.AddDemonstration(e);
        successes += success ? 1 : 0;
      }
      std::printf("stored %d scripted demonstrations (noise %.2f), %d successful\n", demos,
                  demo_noise, successes);
    }
    trainer.Train();
    const auto r = trainer.Evaluate(o.trainer.eval_episodes);
    std::printf("final: %lld episodes, eval success %.1f %% return %.2f, %.0f s\n",
                static_cast<long long>(trainer.episodes_done()), 100.0 * r.success_rate,
                r.mean_return, trainer.elapsed_s());
    return 0;
  } catch (const ConfigError& e) {
    spdlog::error("config: {}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("bdrl-experiment: {}", e.what());
    return 1;
  }
}
