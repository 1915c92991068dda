// EpisodeCollector: groups recorded states (sim_state_t, SIM_STATE) into whole episodes for
// bdrl-render, one episode in progress per (run id, env id). No LCM and no threads.
//
// An episode is complete when its states arrive as steps 0, 1, ..., N in order and step N has
// last = true. An episode that misses a step, is joined after step 0, or is replaced by a new
// step 0 before its last state is counted once in incomplete_episodes() and never returned.
// A state that fails validation (unknown task, bad nq, step out of range, NaN/Inf) is counted
// in bad_states() and leaves its episode incomplete.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "bdrl/sim_state_t.hpp"
#include "render_service/episode_renderer.h"
#include "sim_service/fetch_env.h"

namespace bdrl::sim {

// A complete recorded episode, ready to render.
struct RecordedEpisode {
  std::string run_id;
  int32_t env_id = 0;
  int64_t episode = 0;
  int64_t seed = 0;
  TaskId task = TaskId::kReach;
  int32_t evaluation = 0;    // 0: training; k >= 1: the run's k-th evaluation
  int32_t eval_episode = 0;  // episode within the evaluation
  std::string algorithm;
  bool bayes = false;
  std::vector<EpisodeFrame> frames;  // steps 0..N
};

class EpisodeCollector {
 public:
  // The largest nq accepted (the Fetch models have 15 to 22).
  static constexpr int kMaxNq = 256;

  // Adds one state; returns the episode that this state completes, if any.
  std::optional<RecordedEpisode> Add(const sim_state_t& state);

  int64_t incomplete_episodes() const { return incomplete_episodes_; }
  int64_t bad_states() const { return bad_states_; }
  // Episodes currently being assembled (including broken ones awaiting their last state).
  size_t in_progress() const { return partial_.size(); }

 private:
  struct Partial {
    RecordedEpisode episode;
    bool broken = false;  // missed a state: counted, waits for its last state to be discarded
  };
  using Key = std::pair<std::string, int32_t>;  // (run id, env id)

  static bool Valid(const sim_state_t& state);
  void MarkBroken(Partial& partial);

  std::map<Key, Partial> partial_;
  int64_t incomplete_episodes_ = 0;
  int64_t bad_states_ = 0;
};

}  // namespace bdrl::sim
