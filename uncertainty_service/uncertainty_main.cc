// bdrl-uncertainty: the Bayesian network service (BAYES_REQUEST -> BAYES_UNCERTAINTY, trains
// from AGENT_EPISODE_DATA, BAYES_TRAIN statistics, HEARTBEAT at 1 Hz). A thin shell: parses the
// options, then runs an UncertaintyServer behind its UncertaintyEndpoint (the threads, the
// asynchronous and lockstep modes).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <string>

#include "common/cpu_list.h"
#include "common/signals.h"
#include "rl/task_dims.h"
#include "uncertainty_service/uncertainty_endpoint.h"
#include "uncertainty_service/uncertainty_options.h"
#include "uncertainty_service/uncertainty_server.h"

namespace {

// The value of --config FILE or --config=FILE, looked for before the flags are parsed: the
// file's settings become the flags' defaults, so a flag given overrides them.
std::string ConfigArgument(int argc, char** argv) {
  std::string path;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--config" && i + 1 < argc) path = argv[i + 1];
    if (a.rfind("--config=", 0) == 0) path = a.substr(9);
  }
  return path;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bdrl-uncertainty: MC-dropout Bayesian network and action selector over LCM"};
  bdrl::uncertainty::UncertaintyServerConfig config;
  bdrl::uncertainty::EndpointOptions shell;
  std::string task;
  int state_dim = 0;
  uint64_t seed = 1;
  bool fixed_dropout = false;
  std::string config_path = ConfigArgument(argc, argv);
  if (!config_path.empty()) {
    try {
      bdrl::uncertainty::RunKeys run;
      bdrl::uncertainty::UncertaintyOptions u;
      bdrl::uncertainty::ReadRunConfig(config_path, &run, &u);
      const bdrl::uncertainty::UncertaintySettings r =
          bdrl::uncertainty::ResolveUncertainty(run, u);
      config = r.server;
      shell.checkpoint = r.checkpoint;
      shell.checkpoint_every = r.checkpoint_every;
      shell.stats_every = r.stats_every;
      shell.updates_per_episode = r.updates_per_episode;
      shell.lockstep = r.lockstep;
      shell.lockstep_config = r.lockstep_config;
      task = run.task;
      state_dim = config.network.state_dim;
      seed = config.seed;
      fixed_dropout = !config.network.concrete_dropout;
    } catch (const bdrl::ConfigError& e) {
      spdlog::error("config: {}", e.what());
      return 2;
    }
  }
  app.add_option("--config", config_path,
                 "a run's config.yaml (or any config of bdrl-agent): its task, seed, her/her_k, "
                 "energy_priority, checkpoint_every, bayes_lockstep, run_name and uncertainty.* "
                 "keys; the flags below override them");
  app.add_option("--task", task, "derive --state-dim from the task's sizes (FetchReach 13)");
  app.add_option("--state-dim", state_dim, "normalised [observation, goal] length")
      ->check(CLI::Range(4, 4096));
  app.add_option("--run-id", config.run_id, "serve only this run (default: any)");
  app.add_option("--lcm-url", shell.url, "LCM URL (default: $LCM_DEFAULT_URL, then udpm ttl=0)");
  app.add_option("--seed", seed, "network init, training draws and dropout masks");
  app.add_option("--mc-samples", config.estimator.mc_samples, "T dropout samples")
      ->check(CLI::Range(1, 1000));
  app.add_flag("--fixed-dropout", fixed_dropout,
               "keep p fixed (the baseline design) instead of learning it (concrete dropout)");
  app.add_option("--dropout", config.network.dropout, "dropout rate p (initial, if learned)")
      ->check(CLI::Range(0.0, 0.95));
  app.add_option("--warmup-episodes", config.warmup_episodes, "N_warm")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--warmup-updates", config.warmup_updates, "updates before the selector acts")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--hidden", config.network.hidden, "trunk hidden sizes")->expected(1, 8);
  app.add_option("--return-hidden", config.network.return_hidden, "return head hidden units")
      ->check(CLI::Range(1, 4096));
  app.add_option("--energy-priority", config.trainer.energy_priority.fraction,
                 "EBP fraction of draws by trajectory energy, as the agent (0: uniform)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--energy-clip", config.trainer.energy_priority.clip, "EBP per-step clip")
      ->check(CLI::PositiveNumber);
  app.add_option("--her-k", config.trainer.her_k, "HER future k (0: off), as the agent")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--batch-size", config.trainer.batch_size)->check(CLI::Range(1, 65536));
  app.add_option("--updates-per-episode", shell.updates_per_episode, "update budget; 0 unlimited")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--lockstep", shell.lockstep,
               "deterministic: replies depend on the request stream only, not on timing");
  app.add_option("--lockstep-gap", shell.lockstep_config.gap_s,
                 "seconds to wait for a missing episode before skipping it")
      ->check(CLI::Range(0.0, 60.0));
  app.add_option("--lockstep-wait", shell.lockstep_config.wait_s,
                 "seconds a request waits for its snapshot")
      ->check(CLI::Range(0.0, 60.0));
  std::string serve_cpus, train_cpus;
  app.add_option("--serve-cpus", serve_cpus, "CPU list of the serving thread (e.g. the agent's)");
  app.add_option("--train-cpus", train_cpus, "CPU list of the training thread");
  app.add_option("--stats-every", shell.stats_every, "episodes between BAYES_TRAIN messages")
      ->check(CLI::PositiveNumber);
  app.add_option("--checkpoint", shell.checkpoint,
                 "state file: weights, normalisers, counts, Adam, replay (loaded if present)");
  app.add_option("--checkpoint-every", shell.checkpoint_every,
                 "episodes between checkpoints (0: only at exit; bdrl-launch passes the "
                 "agent's checkpoint_every)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--init-from", shell.init_from,
                 "state file to start from while --checkpoint does not exist (bdrl-launch "
                 "--resume: the resumed run's bayes.bnn)");
  CLI11_PARSE(app, argc, argv);
  // A --task flag over a config's task derives the state length again.
  if (app.count("--task") > 0 && app.count("--state-dim") == 0) state_dim = 0;
  config.network.concrete_dropout = !fixed_dropout;
  if (shell.lockstep && shell.updates_per_episode <= 0) {
    spdlog::error("--updates-per-episode: --lockstep needs a budget > 0");
    return 2;
  }
  shell.lockstep_config.updates_per_episode = shell.updates_per_episode;
  try {
    if (!serve_cpus.empty()) shell.serve_cpus = bdrl::ParseCpuList(serve_cpus);
    if (!train_cpus.empty()) shell.train_cpus = bdrl::ParseCpuList(train_cpus);
  } catch (const std::invalid_argument& e) {
    spdlog::error("--serve-cpus/--train-cpus: {}", e.what());
    return 2;
  }

  // No --task: the object tasks' size, so a bare service serves Push, PickAndPlace and Slide.
  if (const bdrl::rl::TaskDims* dims = bdrl::rl::FindTaskDims(task.empty() ? "FetchPush" : task)) {
    if (state_dim == 0) state_dim = dims->state_dim();
    config.network.action_dim = dims->action_dim;
    config.goal_dim = dims->goal_dim;
    config.trainer.max_steps = dims->max_steps;
  } else if (state_dim == 0) {
    spdlog::error("--task: unknown task '{}'", task);
    return 2;
  }
  config.network.state_dim = state_dim;
  config.seed = seed;
  bdrl::InstallStopHandlers();
  try {
    bdrl::uncertainty::UncertaintyServer server(config);
    bdrl::uncertainty::UncertaintyEndpoint endpoint(server, shell);
    return endpoint.Run();
  } catch (const std::exception& e) {
    spdlog::error("bdrl-uncertainty: {}", e.what());
    return 1;
  }
}
