#include "uncertainty_service/uncertainty_endpoint.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <deque>
#include <filesystem>

#include "bdrl/heartbeat_t.hpp"
#include "common/clock.h"
#include "common/cpu_list.h"
#include "common/signals.h"
#include "uncertainty_service/uncertainty_protocol.h"

namespace bdrl::uncertainty {
namespace {

// Saves and sets *checkpointed to the episodes the file holds at least (read before the save:
// an episode added meanwhile may be in the file too, never one fewer).
void SaveCheckpoint(UncertaintyServer& server, const std::string& path,
                    std::atomic<int64_t>* checkpointed) {
  if (path.empty()) return;
  const int64_t episodes = server.episodes();
  server.SaveCheckpoint(path);
  *checkpointed = episodes;
  spdlog::info("bdrl-uncertainty: saved {} ({} episodes)", path, episodes);
}

// The training thread's statistics (on its own LCM handle) and checkpoints, by episodes seen.
class Reporter {
 public:
  Reporter(UncertaintyServer& server, const EndpointOptions& options,
           std::atomic<int64_t>* checkpointed)
      : server_(server), options_(options), checkpointed_(checkpointed), bus_(options.url) {}
  void Poll() {
    if (server_.episodes() - last_stats_ >= options_.stats_every) {
      last_stats_ = server_.episodes();
      const training_stats_t stats = server_.TakeStats(WallMicros());
      bus_.Publish("BAYES_TRAIN", stats);
      std::string rates;
      for (float p : server_.DropoutRates()) rates += fmt::format(" {:.3f}", p);
      spdlog::info("episode {}: {} updates, reference U_model {:.4f}, dropout rates{}",
                   stats.episode, stats.updates, stats.bayes_reference_u_model, rates);
    }
    if (options_.checkpoint_every > 0 &&
        server_.episodes() - last_checkpoint_ >= options_.checkpoint_every) {
      last_checkpoint_ = server_.episodes();
      SaveCheckpoint(server_, options_.checkpoint, checkpointed_);
    }
  }

 private:
  UncertaintyServer& server_;
  const EndpointOptions& options_;
  std::atomic<int64_t>* checkpointed_;
  LcmBus bus_;
  int64_t last_stats_ = 0, last_checkpoint_ = 0;
};

}  // namespace

UncertaintyEndpoint::UncertaintyEndpoint(UncertaintyServer& server, const EndpointOptions& options)
    : server_(server), options_(options) {
  LoadInitialState();
  if (options_.lockstep) {
    lockstep_ = std::make_unique<LockstepService>(server_, options_.lockstep_config);
  }
  bus_ = std::make_unique<LcmBus>(options_.url);
  const UncertaintyServerConfig& config = server_.config();
  heartbeat_ = std::make_unique<Heartbeat>(
      "bdrl-uncertainty", "state_dim " + std::to_string(config.network.state_dim), config.run_id);
  const auto decode_error = [this](const std::string&, const std::string&) {
    server_.CountDecodeError();
  };
  bus_->Subscribe<uncertainty_request_t>(
      "BAYES_REQUEST",
      [this](const std::string&, const uncertainty_request_t& request) { OnRequest(request); },
      decode_error, 4);
  bus_->Subscribe<episode_data_t>(
      "AGENT_EPISODE_DATA",
      [this](const std::string&, const episode_data_t& episode) { OnEpisode(episode); },
      decode_error);
  bus_->Subscribe<episode_data_t>(
      kEpisodeResendChannel,
      [this](const std::string&, const episode_data_t& episode) { OnResentEpisode(episode); },
      decode_error);
  held_counter_ = server_.RegisterCounter("episodes_held");
  checkpointed_counter_ = server_.RegisterCounter("checkpoint_episodes");
  regained_counter_ = server_.RegisterCounter("regained_episodes");
  // Rare (every uncertainty.snapshot_every episodes): adopting one waits for the update in
  // progress, if any.
  bus_->Subscribe<policy_snapshot_t>(
      "AGENT_POLICY_SNAPSHOT",
      [this](const std::string&, const policy_snapshot_t& snapshot) {
        std::string error;
        if (server_.AddPolicySnapshot(snapshot, &error)) {
          spdlog::info("bdrl-uncertainty: policy snapshot {} ({}, episode {})", snapshot.counter,
                       snapshot.algorithm, snapshot.episode);
        } else {
          spdlog::warn("bdrl-uncertainty: dropped {}", error);
        }
      },
      decode_error, 4);
}

UncertaintyEndpoint::~UncertaintyEndpoint() { StopTraining(); }

// The run's own checkpoint if it exists (a restart), else --init-from (the run this one resumes
// or evaluates, whose network the selector must use), else untrained.
void UncertaintyEndpoint::LoadInitialState() {
  std::string path;
  if (!options_.checkpoint.empty() && std::filesystem::exists(options_.checkpoint)) {
    path = options_.checkpoint;
  } else if (!options_.init_from.empty()) {
    if (!std::filesystem::exists(options_.init_from)) {
      spdlog::warn("bdrl-uncertainty: --init-from {} does not exist: starting untrained",
                   options_.init_from);
      return;
    }
    path = options_.init_from;
  }
  if (path.empty()) return;
  server_.LoadCheckpoint(path);
  checkpointed_ = server_.episodes();
  spdlog::info("bdrl-uncertainty: loaded {} ({} episodes, {} in the replay, {} updates, {})", path,
               server_.episodes(), server_.replay_episodes(), server_.updates(),
               server_.warm() ? "warm" : "warming up");
}

void UncertaintyEndpoint::OnRequest(const uncertainty_request_t& request) {
  const uncertainty_reply_t* reply = nullptr;
  const UncertaintyServer::Outcome outcome = lockstep_ ? lockstep_->HandleRequest(request, &reply)
                                                       : server_.HandleRequest(request, &reply);
  if (outcome == UncertaintyServer::Outcome::kForeign) return;
  if (reply->status == uncertainty_reply_t::STATUS_BAD_REQUEST) {
    spdlog::warn("bad request seq {}: {}", request.seq, reply->error);
  }
  bus_->Publish("BAYES_UNCERTAINTY", *reply);
}

void UncertaintyEndpoint::OnEpisode(const episode_data_t& episode) {
  const std::string& run = server_.config().run_id;
  if (run.empty() || episode.run_id == run) {
    // The first live episode below the count held: the agent resumed from a checkpoint older
    // than this service's state, which holds the abandoned timeline's episodes from there on.
    if (!live_seen_ && episode.episode < server_.episodes()) {
      const int64_t held = server_.episodes();
      const int dropped = server_.RollBackTo(episode.episode);
      spdlog::warn(
          "bdrl-uncertainty: the agent resumed at episode {} while {} were held: dropped the {} "
          "newest from the replay (the abandoned timeline's)",
          episode.episode, held, dropped);
      // The checkpoint loaded held them too: a restart would bring back only the episodes below.
      checkpointed_ = std::min<int64_t>(checkpointed_.load(), server_.episodes());
    }
    live_seen_ = true;
    regained_.OnLive(episode.episode);
  }
  if (lockstep_) {
    lockstep_->Offer(episode);
  } else {
    episodes_.Push(episode);  // unbounded: never refused before Close
  }
}

void UncertaintyEndpoint::OnResentEpisode(const episode_data_t& episode) {
  const std::string& run = server_.config().run_id;
  if ((!run.empty() && episode.run_id != run) || !regained_.Accept(episode.episode)) return;
  // Straight into the replay: the lockstep order has passed these indices (this process
  // started at a later one), and they are the restart's loss, not new data.
  std::string error;
  if (!server_.AddEpisode(episode, &error)) {
    spdlog::warn("dropped a re-sent episode: {}", error);
    return;
  }
  server_.Count(regained_counter_);
}

int UncertaintyEndpoint::Run() {
  const UncertaintyServerConfig& config = server_.config();
  spdlog::info("bdrl-uncertainty: state_dim {}, T {}, dropout {} ({}), {}, on {}",
               config.network.state_dim, config.estimator.mc_samples, config.network.dropout,
               config.network.concrete_dropout ? "learned" : "fixed",
               options_.lockstep ? "lockstep (replies fixed by the seed)" : "asynchronous",
               bus_->url());
  // The training thread is started before the serving thread pins itself, so it does not
  // inherit the serving CPUs; it pins itself to --train-cpus.
  training_ = std::thread([this] {
    if (lockstep_) {
      LockstepLoop();
    } else {
      TrainLoop();
    }
  });
  if (!PinThisThread(options_.serve_cpus)) {
    spdlog::warn("bdrl-uncertainty: could not pin the serving thread to CPUs {}",
                 FormatCpuList(options_.serve_cpus));
  }
  replies_at_beat_ = 0;
  beat_time_ = MonotonicSeconds();
  while (!StopRequested()) {
    bus_->Handle(50);
    Beat(MonotonicSeconds());
  }
  // The agent's last episodes may still be in the socket: read what is queued (bounded).
  for (int i = 0; i < 64 && bus_->Handle(0) > 0; ++i) {
  }
  StopTraining();
  SaveCheckpoint(server_, options_.checkpoint, &checkpointed_);
  heartbeat_->SetState(heartbeat_t::STATE_STOPPED, "stopped");
  heartbeat_->Tick(*bus_, MonotonicSeconds(), BeatCounters(), 0.0);  // the final counts
  spdlog::info("bdrl-uncertainty: stopped after {} requests, {} updates", server_.requests(),
               server_.updates());
  return 0;
}

CounterSet UncertaintyEndpoint::BeatCounters() {
  CounterSet counters = server_.counters();
  // What the agent needs to know to re-send what a restart loses (both only rise).
  const auto set = [&](int id, const char* name, int64_t value) {
    server_.Count(id, value - counters.Get(name));
    counters.Add(name, value - counters.Get(name));
  };
  set(held_counter_, "episodes_held", server_.episodes());
  set(checkpointed_counter_, "checkpoint_episodes", checkpointed_.load());
  return counters;
}

void UncertaintyEndpoint::Beat(double now) {
  if (!heartbeat_->Due(now)) return;
  if (regained_.taken() != regained_logged_) {  // at most once a beat
    spdlog::info("bdrl-uncertainty: regained {} episodes the agent re-sent ({} in all)",
                 regained_.taken() - regained_logged_, regained_.taken());
    regained_logged_ = regained_.taken();
  }
  heartbeat_->SetState(heartbeat_t::STATE_OK,
                       server_.warm()
                           ? "serving"
                           : "warming up (" + std::to_string(server_.episodes()) + "/" +
                                 std::to_string(server_.config().warmup_episodes) + " episodes)");
  const CounterSet counters = BeatCounters();
  const int64_t replies = counters.Get("replies");
  heartbeat_->Tick(
      *bus_, now, counters,
      static_cast<double>(replies - replies_at_beat_) / std::max(now - beat_time_, 1e-9));
  replies_at_beat_ = replies;
  beat_time_ = now;
}

void UncertaintyEndpoint::StopTraining() {
  stop_ = true;
  episodes_.Close();
  if (lockstep_) lockstep_->Stop();
  if (training_.joinable()) training_.join();
  // Episodes received but not yet taken by the training thread go into the replay untrained,
  // so the checkpoint saved next holds every episode the agent sent.
  int added = lockstep_ ? lockstep_->IngestHeld() : 0;
  std::deque<episode_data_t> pending;
  episodes_.PopAllFor(&pending, std::chrono::milliseconds(0));
  added += AddEpisodes(&pending);
  if (added > 0) {
    spdlog::info("bdrl-uncertainty: kept the {} episode(s) still held at the stop, untrained",
                 added);
  }
}

void UncertaintyEndpoint::PinTrainingThread() const {
  if (!PinThisThread(options_.train_cpus)) {
    spdlog::warn("bdrl-uncertainty: could not pin the training thread to CPUs {}",
                 FormatCpuList(options_.train_cpus));
  }
}

int UncertaintyEndpoint::AddEpisodes(std::deque<episode_data_t>* pending) {
  int added = 0;
  for (const auto& episode : *pending) {
    std::string error;
    if (server_.AddEpisode(episode, &error)) {
      ++added;
    } else if (!error.empty()) {
      spdlog::warn("dropped episode data: {}", error);
    }
  }
  pending->clear();
  return added;
}

void UncertaintyEndpoint::TrainLoop() {
  PinTrainingThread();
  Reporter reporter(server_, options_, &checkpointed_);
  std::deque<episode_data_t> pending;
  while (!stop_ && !StopRequested()) {
    const bool budget = options_.updates_per_episode <= 0 ||
                        static_cast<double>(server_.updates()) <
                            options_.updates_per_episode * static_cast<double>(server_.episodes());
    const bool train = server_.CanTrain() && budget;
    // Waits for an episode only when there is no update to do.
    episodes_.PopAllFor(&pending, std::chrono::milliseconds(train ? 0 : 50));
    AddEpisodes(&pending);
    if (train) server_.Train();
    reporter.Poll();
  }
}

void UncertaintyEndpoint::LockstepLoop() {
  PinTrainingThread();
  Reporter reporter(server_, options_, &checkpointed_);
  const CounterSet before = server_.counters();
  int64_t gaps = before.Get("lockstep_gaps"), late = before.Get("lockstep_late");
  double next_check = 0.0;
  while (!stop_ && !StopRequested()) {
    if (!lockstep_->Work()) lockstep_->WaitForWork(0.05);
    reporter.Poll();
    // The counters are a locked copy: looked at once a second, not after every update.
    const double now = MonotonicSeconds();
    if (now < next_check) continue;
    next_check = now + 1.0;
    const CounterSet c = server_.counters();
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

}  // namespace bdrl::uncertainty
