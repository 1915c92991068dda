// bdrl-agent: trains DDPG, TD3, SAC or PPO on a Fetch task served by bdrl-sim processes over
// LCM. A thin shell: the options and the configuration around RunAgent (agent_run.h).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <vector>

#include "agent_service/agent_options.h"
#include "agent_service/agent_run.h"
#include "agent_service/run_schema.h"
#include "common/log_streams.h"
#include "common/signals.h"

namespace bdrl::agent {
namespace {

struct Cli {
  std::string config;
  std::vector<std::string> sets;
  AgentRunOptions run;
  bool print_config = false;
};

AgentOptions BuildOptions(const Cli& cli, const FlatConfig& shortcuts, ConfigSchema* schema,
                          AgentOptions* options, const ServiceOptions& services) {
  FlatConfig flat;
  if (!cli.run.resume.empty()) flat = LoadConfigFile(cli.run.resume + "/config.yaml");
  if (!cli.config.empty()) {
    for (const auto& [k, v] : LoadConfigFile(cli.config)) flat[k] = v;
  }
  for (const auto& [k, v] : shortcuts) flat[k] = v;
  for (const auto& s : cli.sets) ApplyOverride(s, &flat);
  ApplyRunConfig(flat, *schema, options, services);
  // The variants' targets read the agent's networks; default runs publish no snapshots.
  options->trainer.policy_snapshot_every =
      options->trainer.bayes && uncertainty::NeedsPolicySnapshots(services.uncertainty)
          ? services.uncertainty.snapshot_every
          : 0;
  return *options;
}

}  // namespace
}  // namespace bdrl::agent

int main(int argc, char** argv) {
  bdrl::SplitLogStreams();
  using namespace bdrl::agent;
  using bdrl::ConfigError, bdrl::ConfigSchema, bdrl::FlatConfig;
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
  app.add_option("--resume", cli.run.resume, "run folder to continue from its checkpoint");
  app.add_option("--eval", cli.run.eval, "only run N deterministic episodes (with --resume)");
  app.add_option("--lcm-url", cli.run.url, "LCM URL (default: $LCM_DEFAULT_URL)");
  app.add_option("--record-drain", cli.run.record_drain_s,
                 "at the end, wait up to S s for bdrl-logger to acknowledge every record")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--sim-outage", cli.run.sim_outage_s,
                 "when bdrl-sim stops answering, wait up to S s more for it (or its restart) "
                 "before stopping with exit 3 (bdrl-launch sets it)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--print-config", cli.print_config, "print the effective config and exit");
  CLI11_PARSE(app, argc, argv);
  if (!task.empty()) shortcuts["task"] = task;
  if (!algo.empty()) shortcuts["algorithm"] = algo;
  if (!bayes.empty()) shortcuts["bayes"] = bayes;
  if (seed != 0) shortcuts["seed"] = std::to_string(seed);
  if (episodes >= 0) shortcuts["episodes"] = std::to_string(episodes);
  if (envs > 0) shortcuts["envs"] = std::to_string(envs);

  AgentOptions options;
  ServiceOptions services;  // only written to the run's config.yaml
  ConfigSchema schema = MakeRunSchema(&options, &services);
  try {
    BuildOptions(cli, shortcuts, &schema, &options, services);
    if (cli.print_config) {
      std::printf("%s", schema.ToYaml().c_str());
      return 0;
    }
    bdrl::InstallStopHandlers();
    return RunAgent(options, schema, cli.run);
  } catch (const ConfigError& e) {
    spdlog::error("config: {}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("bdrl-agent: {}", e.what());
    return 1;
  }
}
