// BayesResync: the training episodes the agent sent to bdrl-uncertainty (AGENT_EPISODE_DATA),
// kept so that a restarted service regains what it lost, with no LCM. The service's heartbeat
// carries its pid, `episodes_held` (episodes it holds: those of the checkpoint it loaded and
// those received since) and `checkpoint_episodes` (the episodes in its newest checkpoint, which
// a restart would load). Kept are the episodes from the newest checkpoint_episodes on (older
// ones are in that checkpoint), within a byte budget. A beat with another pid than the one known
// is a new incarnation, and so is the first pid heard when that process started (the beat's time
// minus its uptime) after the first episode was sent: the agent missed the beats of the one
// before, which a kill within a second of the agent's start makes likely. Either way every kept
// episode from its episodes_held on is queued and re-sent at a bounded rate on
// AGENT_EPISODE_RESEND (uncertainty_protocol.h; the service drops those it got live). Times are
// the agent's monotonic seconds; an uptime is a duration, so this holds across hosts too. The
// shell publishes and locks around every call.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

namespace bdrl::agent {

struct BayesResyncOptions {
  size_t max_bytes = size_t{64} << 20;  // kept episodes; beyond, the oldest are dropped
  double resend_per_s = 200.0;          // episodes re-sent per second at most
  size_t max_burst = 20;                // episodes per TakeResend
};

class BayesResync {
 public:
  struct Episode {
    int64_t episode = 0;
    std::vector<uint8_t> bytes;  // the encoded episode_data_t, re-sent as first sent
  };

  explicit BayesResync(BayesResyncOptions options = {});

  // A training episode just sent at sent_s (indices increase). Drops the oldest when over
  // max_bytes.
  void Keep(int64_t episode, std::vector<uint8_t> bytes, double sent_s);
  // A heartbeat of the run's bdrl-uncertainty from a process that started at started_s (the
  // beat's arrival minus its uptime). Returns true when it is a new incarnation (a pid after
  // another one, or a first pid that started after the first episode was sent), whose
  // re-sending is then queued: the kept episodes from `held` on.
  bool OnServiceBeat(int32_t pid, int64_t held, int64_t checkpointed, double started_s);
  // The episodes to re-send now: a first burst of max_burst, then resend_per_s on average.
  std::vector<Episode> TakeResend(double now_s);

  int64_t restarts() const { return restarts_; }
  int64_t resent() const { return resent_; }    // episodes re-sent in all
  int64_t dropped() const { return dropped_; }  // kept episodes dropped for the byte budget
  size_t queued() const { return queue_.size(); }
  size_t kept() const { return kept_.size(); }
  // The episodes of the last restart's queue: first and count (for the log line).
  int64_t queued_first() const { return queued_first_; }
  int64_t queued_count() const { return queued_count_; }
  int64_t held_at_restart() const { return held_at_restart_; }
  int32_t pid() const { return pid_; }
  int32_t previous_pid() const { return previous_pid_; }

 private:
  const Episode* Find(int64_t episode) const;

  BayesResyncOptions options_;
  std::deque<Episode> kept_;
  size_t bytes_ = 0;
  std::deque<int64_t> queue_;  // episode indices to re-send, in order
  int32_t pid_ = 0, previous_pid_ = 0;
  double first_sent_s_ = -1.0;  // when the first episode was sent; -1 before
  int64_t restarts_ = 0, resent_ = 0, dropped_ = 0;
  int64_t queued_first_ = -1, queued_count_ = 0, held_at_restart_ = 0;
  double tokens_ = 0.0, last_take_s_ = -1.0;
};

}  // namespace bdrl::agent
