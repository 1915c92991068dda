// UncertaintyServer: bdrl-uncertainty without LCM. Validates and answers uncertainty requests
// (uncertainties, selector, warm-up, evaluation, a cache of recent replies for retransmitted
// seqs), ingests the agent's episodes and runs one training update at a time.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "bdrl/episode_data_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "bdrl/uncertainty_reply_t.hpp"
#include "bdrl/uncertainty_request_t.hpp"
#include "common/counters.h"
#include "uncertainty_service/bayesian_network.h"
#include "uncertainty_service/bayesian_trainer.h"
#include "uncertainty_service/metropolis_hastings_selector.h"
#include "uncertainty_service/uncertainty_estimator.h"

namespace bdrl::uncertainty {

struct UncertaintyServerConfig {
  BayesianNetworkConfig network;
  BayesianTrainerConfig trainer;
  EstimatorConfig estimator;
  SelectorConfig selector;
  int goal_dim = 3;          // desired goal length; obs_dim = state_dim - goal_dim
  int warmup_episodes = 20;  // N_warm: policy actions until trained on this many episodes
  int warmup_updates = 100;  // ... and this many updates
  int max_envs = 256;        // largest num_envs accepted in a request
  int reply_cache = 16;      // recent replies kept for retransmitted seqs
  uint64_t seed = 1;         // network init, training draws, per-request dropout masks
  std::string run_id;        // serve only this run ("" = any)
};

class UncertaintyServer {
 public:
  enum class Outcome { kAnswered, kDuplicate, kForeign };

  /// @throws std::invalid_argument on a bad config.
  explicit UncertaintyServer(const UncertaintyServerConfig& config);

  /// Answers `request`; *reply points at a server-owned reply, valid until the next call.
  /// kForeign (another run_id): *reply is null and nothing should be sent.
  Outcome HandleRequest(const uncertainty_request_t& request, const uncertainty_reply_t** reply);
  /// Stores an episode for training; false (with *error) for a malformed or foreign one.
  bool AddEpisode(const episode_data_t& episode, std::string* error);
  bool CanTrain() const { return trainer_.episodes() > 0; }
  /// One update (requires CanTrain()).
  TrainStats Train();
  /// Trained on N_warm episodes and warmup_updates updates: the selector is active.
  bool warm() const;

  /// The BAYES_TRAIN message; resets the acceptance-rate window.
  training_stats_t TakeStats(int64_t utime);
  void CountDecodeError() { counters_.Add(decode_error_); }
  const CounterSet& counters() const { return counters_; }
  int64_t requests() const { return counters_.Get(requests_); }
  const UncertaintyServerConfig& config() const { return config_; }
  BayesianNetwork& network() { return *net_; }
  BayesianTrainer& trainer() { return trainer_; }
  /// The estimator of the last answered request (scores, proposals; for diagnostics).
  const UncertaintyEstimator& estimator() const { return estimator_; }

 private:
  bool Validate(const uncertainty_request_t& request, std::string* error) const;
  void Answer(const uncertainty_request_t& request, uncertainty_reply_t* reply);
  uncertainty_reply_t* CacheSlot(const uncertainty_request_t& request);

  UncertaintyServerConfig config_;
  std::unique_ptr<BayesianNetwork> net_;
  BayesianTrainer trainer_;
  UncertaintyEstimator estimator_;
  MetropolisHastingsSelector selector_;
  std::vector<uncertainty_reply_t> cache_;
  std::vector<bool> cache_valid_;
  std::vector<float> state_, prev_action_, policy_action_;
  agent::Episode episode_;
  std::string last_run_id_;
  size_t cache_next_ = 0;
  CounterSet counters_;
  int requests_, replies_, duplicates_, bad_request_, decode_error_, episodes_seen_, updates_,
      bad_episode_, foreign_;
  TrainStats last_train_;
  int64_t window_accepted_ = 0, window_proposals_ = 0, env_steps_ = 0;
};

}  // namespace bdrl::uncertainty
