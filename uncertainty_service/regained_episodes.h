// RegainedEpisodes: which re-sent episodes (AGENT_EPISODE_RESEND) a restarted bdrl-uncertainty
// takes, with no LCM. After a restart the agent re-sends the training episodes from the count
// this service reports holding (its loaded checkpoint's) to the newest it had published; those
// that also came live since this process started must not be stored twice. Live episodes come
// in index order, so every episode from the first live one on came live (or was lost on the
// wire, which a re-send does not repair); a re-sent one is taken when it lies below that and
// was not taken before.
#pragma once

#include <cstdint>
#include <limits>
#include <set>

namespace bdrl::uncertainty {

class RegainedEpisodes {
 public:
  // A live training episode (AGENT_EPISODE_DATA) of the run.
  void OnLive(int64_t episode) {
    if (episode >= 0 && episode < first_live_) first_live_ = episode;
  }
  // True when the re-sent `episode` is to be stored (then it counts as taken).
  bool Accept(int64_t episode) {
    if (episode < 0 || episode >= first_live_ || !taken_.insert(episode).second) return false;
    return true;
  }
  int64_t taken() const { return static_cast<int64_t>(taken_.size()); }

 private:
  int64_t first_live_ = std::numeric_limits<int64_t>::max();
  std::set<int64_t> taken_;
};

}  // namespace bdrl::uncertainty
