// EpisodeReplayBuffer: whole episodes, with hindsight relabelling at sampling time
// (Andrychowicz et al. 2017, "future" strategy). For transition t the substitute goal is one of
// ag_{t+1}..ag_T, the achieved goals *after* the action (never ag_t), chosen with probability
// future_p = 1 - 1/(1+k) (0.8 for k = 4); the reward is recomputed from ag_{t+1}.
// The 50-step limit is a truncation, never a terminal: batches carry no done flags.
// Optionally each step carries an exploration bonus b_t in [0, 1] (enable_bonus), and a sampled
// reward becomes min(0, r + scale * b_t) (set_bonus_scale): an intrinsic reward on the failing
// steps that leaves the rewards in [-1, 0], so the critics' target clip still holds.
// Optionally a fraction of the episodes is drawn in proportion to their trajectory energy
// (Zhao & Tresp 2018, "Energy-Based Hindsight Experience Prioritization"): episodes in which the
// achieved goal (the object) was set in motion or lifted, the rare informative ones on Push,
// PickAndPlace and Slide, are replayed more often; relabelling is unchanged.
#pragma once

#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "rl/goal_reward.h"

namespace bdrl::rl {

// One finished episode of T steps. Index t = 0..T for states, 0..T-1 for actions.
struct Episode {
  int num_steps = 0;            // T
  std::vector<float> obs;       // (T+1) x obs_dim
  std::vector<float> achieved;  // (T+1) x goal_dim
  std::vector<float> goal;      // goal_dim (the episode's desired goal)
  std::vector<float> action;    // T x action_dim
  std::vector<float> bonus;     // T exploration bonuses in [0, 1]; empty: none (zeros)
};

// Sampled transitions; rows are aligned.
struct TransitionBatch {
  int size = 0;
  std::vector<float> obs, next_obs;  // size x obs_dim
  std::vector<float> goal;           // size x goal_dim (relabelled where HER chose to)
  std::vector<float> action;         // size x action_dim
  std::vector<float> reward;         // size
};

// reward(ag, g) for n rows; the Fetch sparse reward (goal_reward.h) by default.
using RewardFunction = std::function<void(const float* achieved, const float* goal, int n,
                                          int goal_dim, float* reward)>;
void FetchDenseReward(const float* achieved, const float* goal, int n, int goal_dim,
                      float* reward);  // reward_type dense: -||ag - g||
void FetchSparseReward(const float* achieved, const float* goal, int n, int goal_dim,
                       float* reward);

// One transition drawn for a batch: where it is stored and which goal it is trained toward.
struct DrawnTransition {
  int slot = 0;         // storage slot of the episode (for the row accessors)
  int t = 0;            // step, 0..T-1
  int goal_state = -1;  // -1: the episode's desired goal; else the relabelled ag index, t+1..T
};

// Energy-based episode prioritisation (EBP). fraction = 0 is uniform replay (baselines) and
// draws no extra random numbers, so results stay bit-identical to a buffer without it.
struct EnergyPriority {
  double fraction = 0.0;  // probability that a draw picks its episode by trajectory energy
  double clip = 0.5;      // per-step clip of the energy increase (EBP's clip_energy for Fetch)
  double dt = 0.04;       // seconds per env step (20 x 2 ms), for the velocity
};

// EBP trajectory energy of T+1 achieved goals (3-d positions), Eq. 1-4 of Zhao & Tresp: per
// step E_t = g (z_t - z_0) + |ag_t - ag_{t-1}|^2 / (2 dt^2) (unit mass), and the trajectory
// energy is sum_t clip(E_t - E_{t-1}, 0, clip). Goals of other dimensions use the kinetic term.
double TrajectoryEnergy(const float* achieved, int num_states, int goal_dim, double clip,
                        double dt);

class EpisodeReplayBuffer {
 public:
  // capacity in transitions (1e6 in baselines); whole episodes are evicted oldest first.
  EpisodeReplayBuffer(int64_t capacity_transitions, int num_steps, int obs_dim, int goal_dim,
                      int action_dim, RewardFunction reward = FetchSparseReward);

  void Store(const Episode& episode);  // throws std::invalid_argument on wrong sizes
  // Switches energy prioritisation on for all draws that follow; the stored episodes' energies
  // are recomputed with the new clip and dt.
  void set_energy_priority(const EnergyPriority& p);
  double episode_energy(int i) const { return energy_[static_cast<size_t>(Slot(i))]; }
  // Keeps a bonus per step from now on (before the first Store); episodes stored without one
  // get zeros.
  void enable_bonus();
  bool has_bonus() const { return !bonus_.empty(); }
  // The weight of the stored bonuses in the rewards Sample returns; 0 (the default) adds none.
  void set_bonus_scale(float scale) { bonus_scale_ = scale; }
  float bonus_scale() const { return bonus_scale_; }
  // future_p = 0 turns HER off. Allocation-free once `out` has held a batch this large.
  void Sample(int batch_size, double future_p, std::mt19937_64& rng, TransitionBatch* out) const;
  // T relabelled (obs, goal) rows of one episode, for the normalisers (baselines updates its
  // statistics from a HER sample of each new episode, so goal stats include achieved goals).
  void RelabelledInputs(const Episode& episode, double future_p, std::mt19937_64& rng,
                        std::vector<float>* obs, std::vector<float>* goal) const;

  int num_episodes() const { return size_; }
  int64_t num_transitions() const { return static_cast<int64_t>(size_) * num_steps_; }
  int num_steps() const { return num_steps_; }
  int obs_dim() const { return obs_dim_; }
  int goal_dim() const { return goal_dim_; }
  int action_dim() const { return action_dim_; }
  // Stored episode i (0 = oldest kept), for checkpoints and tests.
  Episode GetEpisode(int i) const;
  // Forgets the k newest episodes (all when k >= num_episodes()): a resumed run's rollback.
  void DropNewest(int k);
  // Forgets every episode (the storage stays allocated). Storing the episodes of GetEpisode(0..)
  // in order afterwards gives a buffer that samples exactly as the original.
  void Clear();

  // Picks the HER goal index for transition t: t + 1 + floor(u * (T - t)), in [t+1, T].
  static int FutureIndex(int t, int num_steps, double u);

  // Draws one transition as Sample does, with its random draws in Sample's order ([energy
  // coin, when prioritised], episode, t, HER coin, HER index), so a replay built on this buffer
  // relabels exactly as the agent.
  DrawnTransition Draw(double future_p, std::mt19937_64& rng) const;
  // Rows of a stored episode by slot: o_t, ag_0..ag_T, the desired goal, a_t.
  const float* obs_row(int slot, int t) const {
    return &obs_[static_cast<size_t>((slot * (num_steps_ + 1) + t) * obs_dim_)];
  }
  const float* achieved_rows(int slot) const {
    return &achieved_[static_cast<size_t>(slot * (num_steps_ + 1) * goal_dim_)];
  }
  const float* goal_row(int slot) const { return &goal_[static_cast<size_t>(slot * goal_dim_)]; }
  const float* action_row(int slot, int t) const {
    return &action_[static_cast<size_t>((slot * num_steps_ + t) * action_dim_)];
  }
  // The goal a drawn transition trains toward.
  const float* goal_of(const DrawnTransition& d) const {
    return d.goal_state < 0 ? goal_row(d.slot) : achieved_rows(d.slot) + d.goal_state * goal_dim_;
  }

 private:
  int Slot(int i) const { return (head_ + capacity_ - size_ + i) % capacity_; }
  // Fenwick tree over slot energies: point update and weighted draw in O(log capacity).
  void SetEnergy(int slot, double energy);
  double EnergyTotal() const;        // the tree's sum over all slots
  int DrawByEnergy(double u) const;  // u in [0, EnergyTotal())

  int capacity_, num_steps_, obs_dim_, goal_dim_, action_dim_;
  RewardFunction reward_;
  int head_ = 0, size_ = 0;
  std::vector<float> obs_, achieved_, goal_, action_;
  std::vector<float> bonus_;  // capacity x T when enabled, else empty
  float bonus_scale_ = 0.0f;
  mutable std::vector<float> next_achieved_, row_bonus_;  // Sample() scratch
  EnergyPriority priority_;
  std::vector<double> energy_, energy_tree_;  // per slot; Fenwick sums (1-based)
};

}  // namespace bdrl::rl
