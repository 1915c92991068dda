// bdrl-experiment: the agent's Trainer on in-process FetchEnvs (no LCM, no sim process), for
// sweeps and diagnosis, with bdrl-agent's config keys; progress lines with the behaviour
// statistics of experiment_diagnostics.h. With --checkpoint it only evaluates a saved agent.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <string>
#include <vector>

#include "agent_service/env_adapters.h"
#include "agent_service/experiment_diagnostics.h"
#include "agent_service/run_schema.h"
#include "common/clock.h"

namespace bdrl::agent {
namespace {

struct Cli {
  std::string config, checkpoint;
  std::vector<std::string> sets;
  int report = 100, eval = 0, demos = 0;
  double demo_noise = 0.3;
};

int Run(const Cli& cli) {
  AgentOptions o;
  // A run's config.yaml holds the other services' keys too; accepted (and checked), unused here.
  ServiceOptions services;
  ConfigSchema schema = MakeRunSchema(&o, &services);
  FlatConfig flat = cli.config.empty() ? FlatConfig{} : LoadConfigFile(cli.config);
  for (const auto& s : cli.sets) ApplyOverride(s, &flat);
  ApplyRunConfig(flat, schema, &o, services);
  const sim::TaskId task = RequireTask(o.task);
  FetchVectorEnv fetch(task, o.envs);
  DenseRewardEnv dense(fetch);
  VectorEnv& env = o.reward_type == "dense" ? static_cast<VectorEnv&>(dense) : fetch;
  AlgorithmPair algo =
      MakeAlgorithm(o, env.spec().obs_dim + env.spec().goal_dim, env.spec().action_dim);
  ExperimentDiagnostics diag(sim::GetTaskParams(task).has_object, cli.report, MonotonicSeconds());
  o.trainer.run_id = "experiment";
  o.trainer.eval_data = true;
  Trainer trainer(o.trainer, env, std::move(algo.off_policy), std::move(algo.on_policy), &diag);
  if (!cli.checkpoint.empty()) {
    trainer.LoadCheckpoint(cli.checkpoint);
    diag.ReportCheckpoint(cli.checkpoint, trainer.Evaluate(std::max(cli.eval, 1)));
    return 0;
  }
  if (cli.demos > 0) {
    if (task != sim::TaskId::kPush) throw ConfigError("--demo-episodes needs FetchPush");
    diag.ReportDemonstrations(
        cli.demos, cli.demo_noise,
        AddPushDemonstrations(cli.demos, cli.demo_noise, o.trainer.seed, &trainer));
  }
  trainer.Train();
  const evaluation_result_t r = trainer.Evaluate(o.trainer.eval_episodes);
  diag.ReportFinal(trainer.episodes_done(), r, trainer.elapsed_s());
  return 0;
}

}  // namespace
}  // namespace bdrl::agent

int main(int argc, char** argv) {
  CLI::App app{"bdrl-experiment: bdrl-agent's trainer on in-process Fetch envs, with diagnostics"};
  bdrl::agent::Cli cli;
  app.add_option("--config", cli.config, "YAML config file (configs/)");
  app.add_option("--set", cli.sets, "override key=value (repeatable)");
  app.add_option("--report", cli.report, "training episodes per progress line");
  app.add_option("--checkpoint", cli.checkpoint, "evaluate this checkpoint.bnn only");
  app.add_option("--eval", cli.eval, "deterministic episodes for --checkpoint");
  app.add_option("--demo-episodes", cli.demos, "FetchPush only: scripted episodes stored first");
  app.add_option("--demo-noise", cli.demo_noise,
                 "probability of a random action in a demonstration");
  CLI11_PARSE(app, argc, argv);
  try {
    return bdrl::agent::Run(cli);
  } catch (const bdrl::ConfigError& e) {
    spdlog::error("config: {}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("bdrl-experiment: {}", e.what());
    return 1;
  }
}
