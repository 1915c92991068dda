// UncertaintyServer: bdrl-uncertainty without LCM. A coordinator: it validates requests and
// answers them with the estimator (Eqs. 7-11) on a serving copy of B_phi, the selector's
// action choice (MetropolisHastingsSelector::Choose) and a ReplyCache for retransmitted seqs;
// it hands the agent's episodes to the trainer and the ReferenceTracker, and runs one training
// update at a time.
//
// Locking. Requests may be answered on one thread while another trains; there are two locks,
// never held together except training -> serving (the weight copy below):
// - the training lock: net_, params_, trainer_, reference_, episode_, last_train_. AddEpisode,
//   Train, Snapshot, TakeStats, ReferenceModelUncertainty, DropoutRates, Save/LoadCheckpoint.
// - the serving lock (serving_.mutex): everything in serving_. HandleRequest takes only this
//   one, so a reply never waits for an update in progress: Train() refreshes the serving copy
//   after each update (a short copy under both locks), or lockstep swaps in a WeightSnapshot.
// counters_ locks itself; episodes_ and updates_done_ are atomics, written under the training
// lock; config_ and selector_ are read-only. CanTrain and replay_episodes read the replay
// unlocked: call them on the training thread, or while it is not running.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "bdrl/episode_data_t.hpp"
#include "bdrl/policy_snapshot_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "bdrl/uncertainty_reply_t.hpp"
#include "bdrl/uncertainty_request_t.hpp"
#include "common/counters.h"
#include "common/nn/rng.h"
#include "common/nn/serialize.h"
#include "uncertainty_service/bayesian_network.h"
#include "uncertainty_service/bayesian_trainer.h"
#include "uncertainty_service/metropolis_hastings_selector.h"
#include "uncertainty_service/reference_tracker.h"
#include "uncertainty_service/reply_cache.h"
#include "uncertainty_service/service_counters.h"
#include "uncertainty_service/uncertainty_estimator.h"

namespace bdrl::uncertainty {

struct UncertaintyServerConfig {
  BayesianNetworkConfig network;
  BayesianTrainerConfig trainer;
  EstimatorConfig estimator;
  SelectorConfig selector;
  int goal_dim = 3;            // desired goal length; obs_dim = state_dim - goal_dim
  int warmup_episodes = 20;    // N_warm: policy actions until trained on this many episodes
  int warmup_updates = 100;    // ... and this many updates
  int max_envs = 256;          // largest num_envs accepted in a request
  int reply_cache = 16;        // recent replies kept for retransmitted seqs
  int reference_states = 128;  // states kept from the first episodes to track U_model on
  int reference_stride = 4;    // keep every 4th step of an episode
  uint64_t seed = 1;           // network init, training draws, per-request dropout masks
  std::string run_id;          // serve only this run ("" = any)
};

// B_phi's weights at one point of training, for the lockstep mode (lockstep.h): `key` k means
// "trained on the episodes before k, with their whole update budget".
struct WeightSnapshot {
  int64_t key = 0;
  std::vector<nn::Matrix> values;  // in parameters() order
  bool warm = false;               // warm() when it was taken
};

class UncertaintyServer {
 public:
  enum class Outcome { kAnswered, kDuplicate, kForeign };

  /// @throws std::invalid_argument on a bad config.
  explicit UncertaintyServer(const UncertaintyServerConfig& config);

  /// Answers `request`; *reply points at a server-owned reply, valid until the next call.
  /// kForeign (another run_id): *reply is null and nothing should be sent.
  Outcome HandleRequest(const uncertainty_request_t& request, const uncertainty_reply_t** reply);
  /// As above, but a new request is answered with `weights` (swapped into the serving copy
  /// when its key changes; null: the latest update's) and its dropout masks drawn from stream
  /// `mask_stream` instead of the request's seq (the agent's seqs start at its wall clock).
  Outcome HandleRequest(const uncertainty_request_t& request, const uncertainty_reply_t** reply,
                        const WeightSnapshot* weights, uint64_t mask_stream);
  /// The request is well formed for this service (the checks HandleRequest replies to).
  bool Validate(const uncertainty_request_t& request, std::string* error) const;
  /// The current trained weights under `key` (training lock).
  WeightSnapshot Snapshot(int64_t key);
  /// Stores an episode for training; false (with *error) for a malformed or foreign one.
  bool AddEpisode(const episode_data_t& episode, std::string* error);
  /// Adopts the agent's networks for the variants' targets (uncertainty.return_target critic,
  /// uncertainty.action_target policy) after PolicyTargets::Check: sizes this service's
  /// dimensions imply, finite values, this run's id, a counter newer than the one held. Else
  /// false with *error, counted as bad_snapshot, stale_snapshot or foreign_snapshot.
  bool AddPolicySnapshot(const policy_snapshot_t& snapshot, std::string* error);
  /// The counter of the snapshot held; -1: none.
  int64_t policy_snapshot_counter() const;
  /// Episodes are in the replay (restored by a checkpoint load, except from an older file).
  bool CanTrain() const { return trainer_.replay().num_episodes() > 0; }
  /// One update (requires CanTrain()). sync_serving: requests see it at once (the asynchronous
  /// mode); false leaves the serving copy to WeightSnapshots (lockstep).
  TrainStats Train(bool sync_serving = true);
  /// Trained on N_warm episodes and warmup_updates updates: the selector is active.
  bool warm() const;

  /// The BAYES_TRAIN message; resets the acceptance-rate window.
  training_stats_t TakeStats(int64_t utime);
  /// Eq. 8 averaged over the reference states: fixed states from the first episodes seen,
  /// normalised with the current statistics. Unlike the per-step U_model, which follows the
  /// agent into new states, this isolates how B_phi's epistemic uncertainty shrinks as it
  /// trains on them. 0 before the first episode.
  double ReferenceModelUncertainty();
  /// Dropout rates of the trunk's layers, then the action head's (learned or fixed).
  std::vector<float> DropoutRates() const;
  void CountDecodeError() { Count(ids_.decode_error); }
  /// A counter of the shell's own (shown on the heartbeat with the server's).
  int RegisterCounter(const std::string& name);
  void Count(int index, int64_t amount = 1);
  /// A snapshot of the counters (they change on both threads).
  CounterSet counters() const;
  int64_t requests() const { return counters().Get(ids_.requests); }
  int64_t episodes() const { return episodes_; }
  /// The agent resumed at episode `first` below the episodes held: the replay forgets the
  /// episodes from `first` on (those of the timeline it abandoned), counted as
  /// rolled_back_episodes. Returns how many were dropped (0 when first >= episodes()).
  int RollBackTo(int64_t first);
  int replay_episodes() const { return trainer_.replay().num_episodes(); }
  int64_t updates() const { return updates_done_; }
  const UncertaintyServerConfig& config() const { return config_; }
  /// The trained weights (read them only: loads go through LoadCheckpoint, which also
  /// refreshes the serving copy).
  std::vector<nn::Parameter> parameters();
  /// Writes B_phi's weights, the trainer's State() (normalisers, counts, Adam, random stream,
  /// replay) and the reference states to `path` atomically, under the training lock.
  void SaveCheckpoint(const std::string& path);
  /// Reads SaveCheckpoint's file: the loaded service is warm again if it was when saved, so a
  /// resumed or evaluated run executes the selector's actions at once, and it trains on the
  /// saved replay as the saved service would have. @throws std::runtime_error as LoadTensors
  /// (nothing is changed then; a file of another layout or format version is rejected), or on
  /// state that does not decode.
  void LoadCheckpoint(const std::string& path);
  /// The estimator of the last answered request (scores, proposals; for diagnostics; the
  /// caller must not answer requests on another thread meanwhile).
  const UncertaintyEstimator& estimator() const { return serving_.estimator; }

 private:
  // What answers requests, all under its mutex (the serving lock).
  struct Serving {
    Serving(const UncertaintyServerConfig& config, uint64_t init_seed);
    std::mutex mutex;
    std::unique_ptr<BayesianNetwork> net;  // the serving copy of B_phi
    std::vector<nn::Parameter> params;
    UncertaintyEstimator estimator;  // on net
    ReplyCache cache;
    std::vector<float> state, prev_action, policy_action;  // the request's rows, flattened
    std::vector<uint64_t> thompson_seeds;                  // selector thompson: omega per env
    // net holds WeightSnapshot `key` if `snapshot`, else the latest update's weights.
    int64_t key = 0;
    bool snapshot = false;
    int64_t window_accepted = 0, window_proposals = 0;  // the chains' since TakeStats
  };
  struct CounterIds {
    int requests, replies, duplicates, bad_request, decode_error, episodes_seen, updates,
        bad_episode, foreign, snapshots, bad_snapshot, stale_snapshot, foreign_snapshot,
        mc_fallback, executed_fallback, bad_network_action, rolled_back;
  };

  void Answer(const uncertainty_request_t& request, bool active, uint64_t mask_stream,
              uncertainty_reply_t* reply);  // serving lock held
  void SyncServingWeights();                // training lock held
  // B_phi's weights, the trainer's State(file), the reference states: the checkpoint file's
  // tensors, in order (file null: ours, to save; else the layout of that file, to load).
  std::vector<nn::NamedTensor> CheckpointTensors(const std::vector<nn::TensorInfo>* file);

  const UncertaintyServerConfig config_;
  const MetropolisHastingsSelector selector_;
  // The training side (training lock).
  mutable std::mutex train_mutex_;
  std::unique_ptr<BayesianNetwork> net_;  // B_phi as trained
  std::vector<nn::Parameter> params_;
  BayesianTrainer trainer_;
  ReferenceTracker reference_;
  rl::Episode episode_;  // AddEpisode's decoded episode
  TrainStats last_train_;
  std::atomic<int64_t> episodes_{0}, updates_done_{0};
  Serving serving_;
  ServiceCounters counters_;
  CounterIds ids_;
};

}  // namespace bdrl::uncertainty
