// UncertaintyEndpoint: bdrl-uncertainty's LCM side and threads, around an UncertaintyServer.
// BAYES_REQUEST -> BAYES_UNCERTAINTY on the serving (calling) thread, AGENT_EPISODE_DATA to the
// training thread, BAYES_TRAIN statistics and checkpoints by episodes seen, HEARTBEAT at 1 Hz.
// Asynchronous mode: the serving thread answers requests as they arrive and queues episodes;
// the training thread ingests the queued episodes and trains within the update budget, so a
// reply never waits for an update (the server swaps in the new weights between requests).
// Lockstep mode (bdrl-launch's default): the same two threads run lockstep.h's deterministic
// schedule instead. A restarted service regains the episodes it lost from the agent: the
// heartbeat shows episodes_held (the loaded checkpoint's and those received since) and
// checkpoint_episodes (in the newest checkpoint); the agent re-sends the rest on
// AGENT_EPISODE_RESEND, which go straight into the replay (regained_episodes), those that also
// came live dropped (RegainedEpisodes).
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "bdrl/episode_data_t.hpp"
#include "bdrl/uncertainty_request_t.hpp"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "common/work_queue.h"
#include "uncertainty_service/lockstep.h"
#include "uncertainty_service/regained_episodes.h"
#include "uncertainty_service/uncertainty_server.h"

namespace bdrl::uncertainty {

struct EndpointOptions {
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
  LockstepConfig lockstep_config;
};

class UncertaintyEndpoint {
 public:
  /// Loads the starting state into `server` (its own checkpoint if it exists, else init_from),
  /// then opens the bus and subscribes. `server` must outlive the endpoint.
  /// @throws as LoadCheckpoint, LockstepService and LcmBus.
  UncertaintyEndpoint(UncertaintyServer& server, const EndpointOptions& options);
  ~UncertaintyEndpoint();
  UncertaintyEndpoint(const UncertaintyEndpoint&) = delete;
  UncertaintyEndpoint& operator=(const UncertaintyEndpoint&) = delete;

  /// Serves on the calling thread until StopRequested(), training on a second thread; then
  /// stops training, saves the checkpoint and sends the last heartbeat. Returns the exit code.
  int Run();

 private:
  void LoadInitialState();
  void OnRequest(const uncertainty_request_t& request);
  void OnEpisode(const episode_data_t& episode);
  void OnResentEpisode(const episode_data_t& episode);
  void SaveState();  // the checkpoint, and checkpointed_
  void Beat(double now);
  // The server's counters with the replay's and the checkpoint's episode counts brought up to
  // date: what every beat carries, the final one too.
  CounterSet BeatCounters();
  void StopTraining();
  void PinTrainingThread() const;
  // Adds the queued episodes to the replay (a rejected one is logged and counted) and clears
  // `pending`; returns how many the server took.
  int AddEpisodes(std::deque<episode_data_t>* pending);
  void TrainLoop();     // asynchronous: ingest queued episodes, train within the budget
  void LockstepLoop();  // LockstepService's schedule, checked every 50 ms for gaps

  UncertaintyServer& server_;
  const EndpointOptions options_;
  std::unique_ptr<LockstepService> lockstep_;  // null: asynchronous
  std::unique_ptr<LcmBus> bus_;
  std::unique_ptr<Heartbeat> heartbeat_;
  WorkQueue<episode_data_t> episodes_;  // serving -> training thread (asynchronous mode)
  std::atomic<bool> stop_{false};
  std::thread training_;
  RegainedEpisodes regained_;             // serving thread
  bool live_seen_ = false;                // serving thread: a live episode of the run came
  std::atomic<int64_t> checkpointed_{0};  // episodes in the newest checkpoint (saved or loaded)
  int held_counter_ = 0, checkpointed_counter_ = 0, regained_counter_ = 0;
  int64_t regained_logged_ = 0;  // regained_.taken() at the last log line
  int64_t replies_at_beat_ = 0;
  double beat_time_ = 0.0;
};

}  // namespace bdrl::uncertainty
