// Lockstep: bdrl-uncertainty's deterministic mode. In the asynchronous mode a request sees
// whatever update the training thread has reached, so two runs with one seed part ways at the
// first reply. Here every reply is a function of the request stream alone:
// - episodes are ingested strictly in index order, each after the whole update budget of the
//   ones before it (floor(updates_per_episode x ingested));
// - before ingesting episode k the training thread keeps the weights as snapshot k ("trained
//   on the episodes before k");
// - a request of agent episode E for n envs is answered with snapshot E - n: the one of the
//   batch before, whose episodes arrived a whole batch earlier. Training on the latest batch
//   overlaps the agent's steps (the second core stays in use), and a request waits only if
//   training is more than one batch behind;
// - dropout masks come from the count of distinct requests answered, not the agent's seq
//   (which starts at its wall clock).
// Lost data is bounded in time, never a hang: an episode missing for gap_s while a later one
// or a request needs it is skipped (counter lockstep_gaps); a snapshot not ready after wait_s
// is replaced by the latest one (lockstep_late). Either breaks bit-reproducibility for the run
// and says so in the log and on the heartbeat.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <limits>
#include <map>
#include <mutex>
#include <string>

#include "bdrl/episode_data_t.hpp"
#include "bdrl/uncertainty_reply_t.hpp"
#include "bdrl/uncertainty_request_t.hpp"
#include "uncertainty_service/uncertainty_server.h"

namespace bdrl::uncertainty {

struct LockstepConfig {
  double updates_per_episode = 50;  // update budget per ingested episode (> 0)
  double gap_s = 0.5;               // wait for a missing episode before skipping it
  double wait_s = 5.0;              // wait of a request for its snapshot
  size_t max_buffered = 4096;       // episodes held ahead of their turn
};

class LockstepService {
 public:
  /// Takes the server's current weights as the initial snapshot (call after loading a
  /// checkpoint). @throws std::invalid_argument on a bad config.
  LockstepService(UncertaintyServer& server, const LockstepConfig& config);

  /// An episode from the agent (any thread): held until its turn. Foreign, duplicate or
  /// already-passed episodes are dropped (and counted by the server as it would).
  void Offer(const episode_data_t& episode);
  /// Answers as UncertaintyServer::HandleRequest, with the snapshot the request's batch needs
  /// (waits up to wait_s for it). Requests are answered on one thread.
  UncertaintyServer::Outcome HandleRequest(const uncertainty_request_t& request,
                                           const uncertainty_reply_t** reply);
  /// The training thread's unit of work: one update, or ingesting (or skipping) the next
  /// episode. False when there is nothing to do until more data arrives.
  bool Work();
  /// Blocks until Offer, a request or Stop may have made work, or timeout_s passes.
  void WaitForWork(double timeout_s);
  void Stop();
  /// After Stop, with the training thread joined: ingests every held episode in index order,
  /// without their updates, so the checkpoint saved at exit holds what the agent sent. Returns
  /// how many were ingested.
  int IngestHeld();

  int64_t next_episode() const;  // the next episode index to ingest
  int64_t updates() const;       // updates done in this mode

 private:
  // mutex_ held: keep the current weights as snapshot `key`, drop those no request can need.
  void Publish(int64_t key);
  // `lock` (on mutex_) held: adds one episode to the server's replay with the lock released,
  // and counts it as ingested if the server took it.
  bool Ingest(std::unique_lock<std::mutex>& lock, const episode_data_t& episode);
  bool Has(int64_t episode) const { return buffered_.count(episode) > 0; }

  UncertaintyServer& server_;
  LockstepConfig config_;
  mutable std::mutex mutex_;
  std::condition_variable work_cv_, snapshot_cv_;
  std::map<int64_t, episode_data_t> buffered_;  // by episode index
  std::map<int64_t, WeightSnapshot> snapshots_;
  WeightSnapshot initial_;
  static constexpr int64_t kUnset = std::numeric_limits<int64_t>::min();
  int64_t start_ = kUnset;      // first episode index of this service's life
  int64_t next_ = kUnset;       // next episode to ingest
  int64_t needed_ = kUnset;     // largest snapshot key a request has asked for
  int64_t published_ = kUnset;  // largest snapshot key kept
  int64_t batch_envs_ = 0;      // num_envs of the last request: keys needed are start_ + j n
  int64_t ingested_ = 0;        // episodes ingested (skipped ones not counted)
  int64_t updates_ = 0;         // updates done in this mode
  int64_t last_seq_ = std::numeric_limits<int64_t>::min();
  std::string last_run_;
  uint64_t answered_ = 0;                  // distinct requests answered: the mask stream
  double waiting_since_ = -1.0;            // when the training thread began waiting for next_
  uint64_t events_ = 0, seen_events_ = 0;  // Offer/request/Stop count: no wake-up is missed
  bool stop_ = false;
  int gaps_, late_, dropped_;
};

}  // namespace bdrl::uncertainty
