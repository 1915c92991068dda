#include "agent_service/bayes_resync.h"

#include <algorithm>
#include <utility>

namespace bdrl::agent {

BayesResync::BayesResync(BayesResyncOptions options) : options_(options) {}

void BayesResync::Keep(int64_t episode, std::vector<uint8_t> bytes, double sent_s) {
  if (first_sent_s_ < 0.0) first_sent_s_ = sent_s;
  bytes_ += bytes.size();
  kept_.push_back({episode, std::move(bytes)});
  while (bytes_ > options_.max_bytes && kept_.size() > 1) {
    bytes_ -= kept_.front().bytes.size();
    kept_.pop_front();
    ++dropped_;
  }
}

const BayesResync::Episode* BayesResync::Find(int64_t episode) const {
  const auto it =
      std::lower_bound(kept_.begin(), kept_.end(), episode,
                       [](const Episode& e, int64_t index) { return e.episode < index; });
  return it != kept_.end() && it->episode == episode ? &*it : nullptr;
}

bool BayesResync::OnServiceBeat(int32_t pid, int64_t held, int64_t checkpointed, double started_s) {
  // The first pid heard is a restart too when its process is younger than the first episode
  // sent: whatever ran before it got that episode, and its beats were never heard.
  const bool unseen_predecessor = pid_ == 0 && first_sent_s_ >= 0.0 && started_s > first_sent_s_;
  const bool restarted = pid != pid_ && (pid_ != 0 || unseen_predecessor);
  if (restarted) {
    ++restarts_;
    previous_pid_ = pid_;
    held_at_restart_ = held;
    queue_.clear();  // a restart during a re-send: the new one's own range replaces it
    for (const Episode& e : kept_) {
      if (e.episode >= held) queue_.push_back(e.episode);
    }
    queued_first_ = queue_.empty() ? -1 : queue_.front();
    queued_count_ = static_cast<int64_t>(queue_.size());
    tokens_ = static_cast<double>(options_.max_burst);  // the first burst at once
    last_take_s_ = -1.0;
  }
  pid_ = pid;
  // What the service's newest checkpoint holds comes back with any restart: no longer kept.
  // Not while a re-send is under way, whose episodes may lie below it.
  // A count beyond the episodes kept is not of this timeline (a service that loaded the state of
  // the timeline a resumed agent abandoned, before it rolls back): nothing is dropped for it.
  const bool stale = !kept_.empty() && checkpointed > kept_.back().episode + 1;
  if (queue_.empty() && !stale) {
    while (!kept_.empty() && kept_.front().episode < checkpointed) {
      bytes_ -= kept_.front().bytes.size();
      kept_.pop_front();
    }
  }
  return restarted;
}

std::vector<BayesResync::Episode> BayesResync::TakeResend(double now_s) {
  std::vector<Episode> out;
  if (queue_.empty()) return out;
  if (last_take_s_ >= 0.0) {
    tokens_ = std::min(tokens_ + (now_s - last_take_s_) * options_.resend_per_s,
                       static_cast<double>(options_.max_burst));
  }
  last_take_s_ = now_s;
  while (!queue_.empty() && tokens_ >= 1.0) {
    const Episode* e = Find(queue_.front());
    queue_.pop_front();
    if (e == nullptr) continue;  // dropped for the byte budget meanwhile
    out.push_back(*e);
    tokens_ -= 1.0;
    ++resent_;
  }
  return out;
}

}  // namespace bdrl::agent
