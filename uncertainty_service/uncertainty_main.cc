// bdrl-uncertainty: the Bayesian network service (BAYES_REQUEST -> BAYES_UNCERTAINTY, trains
// from AGENT_EPISODE_DATA, BAYES_TRAIN statistics, HEARTBEAT at 1 Hz). A thin shell around
// UncertaintyServer with two threads: the main thread answers requests as they arrive and
// queues episodes; the training thread ingests the queued episodes and trains within the
// update budget, so a reply never waits for an update (the server swaps in the new weights
// between requests). With --lockstep (bdrl-launch's default) the same two threads run the
// deterministic schedule of lockstep.h instead.
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "bdrl/heartbeat_t.hpp"
#include "common/clock.h"
#include "common/cpu_list.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "common/nn/serialize.h"
#include "common/signals.h"
#include "rl/task_dims.h"
#include "uncertainty_service/lockstep.h"
#include "uncertainty_service/uncertainty_protocol.h"
#include "uncertainty_service/uncertainty_options.h"
#include "uncertainty_service/uncertainty_server.h"

namespace {

using bdrl::uncertainty::LockstepService;
using bdrl::uncertainty::UncertaintyServer;

struct ShellOptions {
  std::string url;
  std::string checkpoint;           // the service's state; loaded at start if present
  std::string init_from;            // loaded instead while `checkpoint` does not exist yet
  int stats_every = 5;              // episodes between BAYES_TRAIN messages
  int checkpoint_every = 100;       // episodes between checkpoints (0: only at exit)
  double updates_per_episode = 50;  // update budget per episode seen; 0 = unlimited
  // CPUs of the serving (main) thread and of the training thread; empty: not pinned. bdrl-launch
  // serves on the agent's CPU: the agent waits for the reply, so the request is answered at
  // once on a core that is awake, instead of waking an idle vCPU (about 1 ms on this VM), and
  // the updates run on the other cores. (A training thread at nice 10, tried before, got 816
  // updates in bayes_netns_test's 120 episodes on a busy machine against 5600 at nice 0.)
  std::vector<int> serve_cpus, train_cpus;
  bool lockstep = false;  // deterministic replies (lockstep.h)
  bdrl::uncertainty::LockstepConfig lockstep_config;
};

void SaveCheckpoint(UncertaintyServer& server, const std::string& path) {
  if (path.empty()) return;
  server.SaveCheckpoint(path);
  spdlog::info("bdrl-uncertainty: saved {}", path);
}

// The run's own checkpoint if it exists (a restart), else --init-from (the run this one resumes
// or evaluates, whose network the selector must use), else untrained.
void LoadInitialState(UncertaintyServer& server, const ShellOptions& shell) {
  std::string path;
  if (!shell.checkpoint.empty() && std::filesystem::exists(shell.checkpoint)) {
    path = shell.checkpoint;
  } else if (!shell.init_from.empty()) {
    if (!std::filesystem::exists(shell.init_from)) {
      spdlog::warn("bdrl-uncertainty: --init-from {} does not exist: starting untrained",
                   shell.init_from);
      return;
    }
    path = shell.init_from;
  }
  if (path.empty()) return;
  server.LoadCheckpoint(path);
  spdlog::info("bdrl-uncertainty: loaded {} ({} episodes, {} in the replay, {} updates, {})", path,
               server.episodes(), server.replay_episodes(), server.updates(),
               server.warm() ? "warm" : "warming up");
}

// Episodes handed from the LCM thread to the training thread.
class EpisodeQueue {
 public:
  void Push(const bdrl::episode_data_t& episode) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      episodes_.push_back(episode);
    }
    ready_.notify_one();
  }
  // Moves every queued episode into *out; waits up to timeout_ms when none is queued and
  // `wait` is set.
  void Take(std::deque<bdrl::episode_data_t>* out, bool wait, int timeout_ms) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (wait && episodes_.empty()) {
      ready_.wait_for(lock, std::chrono::milliseconds(timeout_ms));
    }
    out->swap(episodes_);
    episodes_.clear();
  }
  void Wake() { ready_.notify_all(); }

 private:
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<bdrl::episode_data_t> episodes_;
};

// The training thread's statistics (on its own LCM handle) and checkpoints, by episodes seen.
class Reporter {
 public:
  Reporter(UncertaintyServer& server, const ShellOptions& shell)
      : server_(server), shell_(shell), bus_(shell.url) {}
  void Poll() {
    if (server_.episodes() - last_stats_ >= shell_.stats_every) {
      last_stats_ = server_.episodes();
      const bdrl::training_stats_t stats = server_.TakeStats(bdrl::WallMicros());
      bus_.Publish("BAYES_TRAIN", stats);
      std::string rates;
      for (float p : server_.DropoutRates()) rates += fmt::format(" {:.3f}", p);
      spdlog::info("episode {}: {} updates, reference U_model {:.4f}, dropout rates{}",
                   stats.episode, stats.updates, stats.bayes_reference_u_model, rates);
    }
    if (shell_.checkpoint_every > 0 &&
        server_.episodes() - last_checkpoint_ >= shell_.checkpoint_every) {
      last_checkpoint_ = server_.episodes();
      SaveCheckpoint(server_, shell_.checkpoint);
    }
  }

 private:
  UncertaintyServer& server_;
  const ShellOptions& shell_;
  bdrl::LcmBus bus_;
  int64_t last_stats_ = 0, last_checkpoint_ = 0;
};

void PinTrainingThread(const ShellOptions& shell) {
  if (!bdrl::PinThisThread(shell.train_cpus)) {
    spdlog::warn("bdrl-uncertainty: could not pin the training thread to CPUs {}",
                 bdrl::FormatCpuList(shell.train_cpus));
  }
}

// The asynchronous training thread: ingest queued episodes, train within the budget.
void TrainLoop(UncertaintyServer& server, EpisodeQueue& queue, const ShellOptions& shell,
               const std::atomic<bool>& stop) {
  PinTrainingThread(shell);
  Reporter reporter(server, shell);
  std::deque<bdrl::episode_data_t> pending;
  while (!stop && !bdrl::StopRequested()) {
    const bool budget = shell.updates_per_episode <= 0 ||
                        static_cast<double>(server.updates()) <
                            shell.updates_per_episode * static_cast<double>(server.episodes());
    const bool train = server.CanTrain() && budget;
    queue.Take(&pending, !train, 50);
    for (const auto& episode : pending) {
      std::string error;
      if (!server.AddEpisode(episode, &error) && !error.empty()) {
        spdlog::warn("dropped episode data: {}", error);
      }
    }
    pending.clear();
    if (train) server.Train();
    reporter.Poll();
  }
}

// The lockstep training thread: LockstepService's schedule, checked every 50 ms for gaps.
void LockstepLoop(UncertaintyServer& server, LockstepService& lockstep, const ShellOptions& shell,
                  const std::atomic<bool>& stop) {
  PinTrainingThread(shell);
  Reporter reporter(server, shell);
  const bdrl::CounterSet before = server.counters();
  int64_t gaps = before.Get("lockstep_gaps"), late = before.Get("lockstep_late");
  double next_check = 0.0;
  while (!stop && !bdrl::StopRequested()) {
    if (!lockstep.Work()) lockstep.WaitForWork(0.05);
    reporter.Poll();
    // The counters are a locked copy: looked at once a second, not after every update.
    const double now = bdrl::MonotonicSeconds();
    if (now < next_check) continue;
    next_check = now + 1.0;
    const bdrl::CounterSet c = server.counters();
    if (c.Get("lockstep_gaps") != gaps || c.Get("lockstep_late") != late) {
      gaps = c.Get("lockstep_gaps");
      late = c.Get("lockstep_late");
      spdlog::warn(
          "lockstep: {} episodes skipped as lost, {} replies from a late snapshot: this run's "
          "replies are no longer a function of its seed alone",
          gaps, late);
    }
  }
}

int Run(const bdrl::uncertainty::UncertaintyServerConfig& config, const ShellOptions& shell) {
  UncertaintyServer server(config);
  LoadInitialState(server, shell);
  std::unique_ptr<LockstepService> lockstep;
  if (shell.lockstep) lockstep = std::make_unique<LockstepService>(server, shell.lockstep_config);
  bdrl::LcmBus bus(shell.url);
  bdrl::Heartbeat heartbeat("bdrl-uncertainty",
                            "state_dim " + std::to_string(config.network.state_dim), config.run_id);
  bus.Subscribe<bdrl::uncertainty_request_t>(
      bdrl::uncertainty::kBayesRequestChannel,
      [&](const std::string&, const bdrl::uncertainty_request_t& request) {
        const bdrl::uncertainty_reply_t* reply = nullptr;
        const UncertaintyServer::Outcome outcome = lockstep
                                                       ? lockstep->HandleRequest(request, &reply)
                                                       : server.HandleRequest(request, &reply);
        if (outcome == UncertaintyServer::Outcome::kForeign) return;
        if (reply->status == bdrl::uncertainty_reply_t::STATUS_BAD_REQUEST) {
          spdlog::warn("bad request seq {}: {}", request.seq, reply->error);
        }
        bus.Publish(bdrl::uncertainty::kBayesReplyChannel, *reply);
      },
      [&](const std::string&, const std::string&) { server.CountDecodeError(); }, 4);
  EpisodeQueue queue;
  bus.Subscribe<bdrl::episode_data_t>(
      "AGENT_EPISODE_DATA",
      [&](const std::string&, const bdrl::episode_data_t& episode) {
        if (lockstep) {
          lockstep->Offer(episode);
        } else {
          queue.Push(episode);
        }
      },
      [&](const std::string&, const std::string&) { server.CountDecodeError(); });

  spdlog::info("bdrl-uncertainty: state_dim {}, T {}, dropout {} ({}), {}, on {}",
               config.network.state_dim, config.estimator.mc_samples, config.network.dropout,
               config.network.concrete_dropout ? "learned" : "fixed",
               shell.lockstep ? "lockstep (replies fixed by the seed)" : "asynchronous", bus.url());
  std::atomic<bool> stop{false};
  // The training thread is started before the main thread pins itself, so it does not inherit
  // the serving CPUs; it pins itself to --train-cpus.
  std::thread training([&] {
    if (lockstep) {
      LockstepLoop(server, *lockstep, shell, stop);
    } else {
      TrainLoop(server, queue, shell, stop);
    }
  });
  if (!bdrl::PinThisThread(shell.serve_cpus)) {
    spdlog::warn("bdrl-uncertainty: could not pin the serving thread to CPUs {}",
                 bdrl::FormatCpuList(shell.serve_cpus));
  }
  int64_t replies_at_beat = 0;
  double beat_time = bdrl::MonotonicSeconds();
  while (!bdrl::StopRequested()) {
    bus.Handle(50);
    const double now = bdrl::MonotonicSeconds();
    if (heartbeat.Due(now)) {
      heartbeat.SetState(bdrl::heartbeat_t::STATE_OK,
                         server.warm() ? "serving"
                                       : "warming up (" + std::to_string(server.episodes()) + "/" +
                                             std::to_string(config.warmup_episodes) + " episodes)");
      const bdrl::CounterSet counters = server.counters();
      const int64_t replies = counters.Get("replies");
      heartbeat.Tick(
          bus, now, counters,
          static_cast<double>(replies - replies_at_beat) / std::max(now - beat_time, 1e-9));
      replies_at_beat = replies;
      beat_time = now;
    }
  }
  stop = true;
  queue.Wake();
  if (lockstep) lockstep->Stop();
  training.join();
  SaveCheckpoint(server, shell.checkpoint);
  heartbeat.SetState(bdrl::heartbeat_t::STATE_STOPPED, "stopped");
  heartbeat.Tick(bus, bdrl::MonotonicSeconds(), server.counters(), 0.0);
  spdlog::info("bdrl-uncertainty: stopped after {} requests, {} updates", server.requests(),
               server.updates());
  return 0;
}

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
  ShellOptions shell;
  std::string task;
  int state_dim = 0;
  uint64_t seed = 1;
  bool fixed_dropout = false;
  std::string config_path = ConfigArgument(argc, argv);
  if (!config_path.empty()) {
    try {
      bdrl::agent::AgentOptions run;
      bdrl::uncertainty::UncertaintyOptions u;
      const bdrl::agent::ConfigSchema schema = bdrl::uncertainty::MakeRunSchema(&run, &u);
      schema.Apply(bdrl::agent::LoadConfigFile(config_path));
      bdrl::agent::ValidateAgentOptions(run);
      bdrl::uncertainty::ValidateUncertaintyOptions(run, u);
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
    } catch (const bdrl::agent::ConfigError& e) {
      spdlog::error("config: {}", e.what());
      return 2;
    }
  }
  app.add_option("--config", config_path,
                 "a run's config.yaml (or any config of bdrl-agent): its task, seed, her/her_k, "
                 "energy_priority, checkpoint_every, bayes_lockstep, run_name and uncertainty.* "
                 "keys; the flags below override them");
  app.add_option("--task", task, "derive the sizes from the task (FetchReach: state_dim 13)");
  app.add_option("--state-dim", state_dim, "normalised [observation, goal] length")
      ->check(CLI::Range(4, 4096));
  app.add_option("--run-id", config.run_id, "serve only this run (default: any)");
  app.add_option("--lcm-url", shell.url, "LCM URL (default: $LCM_DEFAULT_URL, then udpm ttl=0)");
  app.add_option("--seed", seed, "network init, training draws and dropout masks");
  app.add_option("--mc-samples", config.estimator.mc_samples, "T dropout samples")
      ->check(CLI::Range(1, 1000));
  app.add_flag("--fixed-dropout", fixed_dropout,
               "keep p fixed (the spec) instead of learning it (concrete dropout)");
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

  // Without --task the sizes are the object tasks' (FetchPush's); an explicit --state-dim
  // needs no known task.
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
    return Run(config, shell);
  } catch (const std::exception& e) {
    spdlog::error("bdrl-uncertainty: {}", e.what());
    return 1;
  }
}
