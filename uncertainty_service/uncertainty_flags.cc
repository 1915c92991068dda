#include "uncertainty_service/uncertainty_flags.h"

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <stdexcept>

#include "common/cpu_list.h"
#include "rl/task_dims.h"
#include "uncertainty_service/uncertainty_options.h"

namespace bdrl::uncertainty {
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

int LoadConfigDefaults(int argc, char** argv, UncertaintyCommandLine* cl) {
  cl->config_path = ConfigArgument(argc, argv);
  if (cl->config_path.empty()) return 0;
  try {
    RunKeys run;
    UncertaintyOptions u;
    ReadRunConfig(cl->config_path, &run, &u);
    const UncertaintySettings r = ResolveUncertainty(run, u);
    cl->config = r.server;
    cl->shell.checkpoint = r.checkpoint;
    cl->shell.checkpoint_every = r.checkpoint_every;
    cl->shell.stats_every = r.stats_every;
    cl->shell.updates_per_episode = r.updates_per_episode;
    cl->shell.lockstep = r.lockstep;
    cl->shell.lockstep_config = r.lockstep_config;
    cl->task = run.task;
    cl->state_dim = cl->config.network.state_dim;
    cl->seed = cl->config.seed;
    cl->fixed_dropout = !cl->config.network.concrete_dropout;
  } catch (const ConfigError& e) {
    spdlog::error("config: {}", e.what());
    return 2;
  }
  return 0;
}

void AddUncertaintyFlags(CLI::App& app, UncertaintyCommandLine* cl) {
  app.add_option("--config", cl->config_path,
                 "a run's config.yaml (or any config of bdrl-agent): its task, seed, her/her_k, "
                 "energy_priority, checkpoint_every, bayes_lockstep, run_name and uncertainty.* "
                 "keys; the flags below override them");
  app.add_option("--task", cl->task, "derive --state-dim from the task's sizes (FetchReach 13)");
  app.add_option("--state-dim", cl->state_dim, "normalised [observation, goal] length")
      ->check(CLI::Range(4, 4096));
  app.add_option("--run-id", cl->config.run_id, "serve only this run (default: any)");
  app.add_option("--lcm-url", cl->shell.url,
                 "LCM URL (default: $LCM_DEFAULT_URL, then udpm ttl=0)");
  app.add_option("--seed", cl->seed, "network init, training draws and dropout masks");
  app.add_option("--mc-samples", cl->config.estimator.mc_samples, "T dropout samples")
      ->check(CLI::Range(1, 1000));
  app.add_flag("--fixed-dropout", cl->fixed_dropout,
               "keep p fixed (the baseline design) instead of learning it (concrete dropout)");
  app.add_option("--dropout", cl->config.network.dropout, "dropout rate p (initial, if learned)")
      ->check(CLI::Range(0.0, 0.95));
  app.add_option("--warmup-episodes", cl->config.warmup_episodes, "N_warm")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--warmup-updates", cl->config.warmup_updates, "updates before the selector acts")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--hidden", cl->config.network.hidden, "trunk hidden sizes")->expected(1, 8);
  app.add_option("--return-hidden", cl->config.network.return_hidden, "return head hidden units")
      ->check(CLI::Range(1, 4096));
  app.add_option("--energy-priority", cl->config.trainer.energy_priority.fraction,
                 "EBP fraction of draws by trajectory energy, as the agent (0: uniform)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--energy-clip", cl->config.trainer.energy_priority.clip, "EBP per-step clip")
      ->check(CLI::PositiveNumber);
  app.add_option("--her-k", cl->config.trainer.her_k, "HER future k (0: off), as the agent")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--batch-size", cl->config.trainer.batch_size)->check(CLI::Range(1, 65536));
  app.add_option("--updates-per-episode", cl->shell.updates_per_episode,
                 "update budget; 0 unlimited")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--lockstep", cl->shell.lockstep,
               "deterministic: replies depend on the request stream only, not on timing");
  app.add_option("--lockstep-gap", cl->shell.lockstep_config.gap_s,
                 "seconds to wait for a missing episode before skipping it")
      ->check(CLI::Range(0.0, 60.0));
  app.add_option("--lockstep-wait", cl->shell.lockstep_config.wait_s,
                 "seconds a request waits for its snapshot")
      ->check(CLI::Range(0.0, 60.0));
  app.add_option("--serve-cpus", cl->serve_cpus,
                 "CPU list of the serving thread (e.g. the agent's)");
  app.add_option("--train-cpus", cl->train_cpus, "CPU list of the training thread");
  app.add_option("--stats-every", cl->shell.stats_every, "episodes between BAYES_TRAIN messages")
      ->check(CLI::PositiveNumber);
  app.add_option("--checkpoint", cl->shell.checkpoint,
                 "state file: weights, normalisers, counts, Adam, replay (loaded if present)");
  app.add_option("--checkpoint-every", cl->shell.checkpoint_every,
                 "episodes between checkpoints (0: only at exit; bdrl-launch passes the "
                 "agent's checkpoint_every)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--init-from", cl->shell.init_from,
                 "state file to start from while --checkpoint does not exist (bdrl-launch "
                 "--resume: the resumed run's bayes.bnn)");
}

int ResolveCommandLine(const CLI::App& app, UncertaintyCommandLine* cl) {
  // A --task flag over a config's task derives the state length again.
  if (app.count("--task") > 0 && app.count("--state-dim") == 0) cl->state_dim = 0;
  cl->config.network.concrete_dropout = !cl->fixed_dropout;
  if (cl->shell.lockstep && cl->shell.updates_per_episode <= 0) {
    spdlog::error("--updates-per-episode: --lockstep needs a budget > 0");
    return 2;
  }
  cl->shell.lockstep_config.updates_per_episode = cl->shell.updates_per_episode;
  try {
    if (!cl->serve_cpus.empty()) cl->shell.serve_cpus = ParseCpuList(cl->serve_cpus);
    if (!cl->train_cpus.empty()) cl->shell.train_cpus = ParseCpuList(cl->train_cpus);
  } catch (const std::invalid_argument& e) {
    spdlog::error("--serve-cpus/--train-cpus: {}", e.what());
    return 2;
  }
  // No --task: the object tasks' size, so a bare service serves Push, PickAndPlace and Slide.
  const std::string& task = cl->task;
  const rl::TaskDims* dims = rl::FindTaskDims(task.empty() ? "FetchPush" : task);
  if (dims == nullptr) {
    spdlog::error("--task: unknown task '{}'", task);
    return 2;
  }
  if (cl->state_dim == 0) cl->state_dim = dims->state_dim();
  cl->config.network.action_dim = dims->action_dim;
  cl->config.goal_dim = dims->goal_dim;
  cl->config.trainer.max_steps = dims->max_steps;
  cl->config.network.state_dim = cl->state_dim;
  cl->config.seed = cl->seed;
  return 0;
}

}  // namespace bdrl::uncertainty
