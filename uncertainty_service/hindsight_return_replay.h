// HindsightReturnReplay: bdrl-uncertainty's own episode replay, stored in an EpisodeReplayBuffer
// and drawn with its Draw, so it relabels exactly as the agent (future strategy, goals from
// ag_{t+1..T}, the same random draws in the same order, reward recomputed from ag_{t+1}). It
// adds what the Bayesian network trains on: the previous action a_{t-1} (zeros at t = 0) and
// the discounted Monte-Carlo return-to-go of the relabelled transition,
//   G_t = sum_{j=t}^{T-1} gamma^{j-t} r(ag_{j+1}, g').
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "rl/replay_buffer.h"

namespace bdrl::uncertainty {

struct ReturnBatch {
  int size = 0;
  std::vector<float> obs;           // size x obs_dim, o_t
  std::vector<float> next_obs;      // size x obs_dim, o_{t+1} (the bootstrapped target's s')
  std::vector<float> goal;          // size x goal_dim (relabelled where HER chose to)
  std::vector<float> action;        // size x action_dim, a_t
  std::vector<float> prev_action;   // size x action_dim, a_{t-1} (zeros at t = 0)
  std::vector<float> reward;        // size, r(ag_{t+1}, g')
  std::vector<float> return_to_go;  // size, G_t
};

class HindsightReturnReplay {
 public:
  HindsightReturnReplay(int64_t capacity_transitions, int num_steps, int obs_dim, int goal_dim,
                        int action_dim, float gamma,
                        rl::RewardFunction reward = rl::FetchSparseReward);

  /// @throws std::invalid_argument on wrong sizes.
  void Store(const rl::Episode& episode);
  /// The agent's energy prioritisation (EBP), so the network trains on the agent's distribution.
  void set_energy_priority(const rl::EnergyPriority& p) { episodes_.set_energy_priority(p); }
  /// Rows (obs, next_obs, goal, action, reward) equal EpisodeReplayBuffer::Sample's for the same
  /// episodes and rng state. Allocation-free once `out` has held a batch this large.
  void Sample(int batch_size, double future_p, std::mt19937_64& rng, ReturnBatch* out) const;
  /// As EpisodeReplayBuffer::RelabelledInputs: T relabelled (obs, goal) rows for the normalisers.
  void RelabelledInputs(const rl::Episode& episode, double future_p, std::mt19937_64& rng,
                        std::vector<float>* obs, std::vector<float>* goal) const;

  /// The stored episodes, for checkpoints (rl::ReplayTensors).
  const rl::EpisodeReplayBuffer& buffer() const { return episodes_; }
  rl::EpisodeReplayBuffer& buffer() { return episodes_; }

  int num_episodes() const { return episodes_.num_episodes(); }
  int num_steps() const { return episodes_.num_steps(); }
  int obs_dim() const { return episodes_.obs_dim(); }
  int goal_dim() const { return episodes_.goal_dim(); }
  int action_dim() const { return episodes_.action_dim(); }

 private:
  float ReturnToGo(const float* achieved, const float* goal, int t) const;

  rl::EpisodeReplayBuffer episodes_;
  float gamma_;
  rl::RewardFunction reward_;
  mutable std::vector<float> next_achieved_, goal_rows_, rewards_;  // Sample() scratch
};

}  // namespace bdrl::uncertainty
