// EpisodeBatch: one lockstep episode of every env of a VectorEnv, as the rollout loop records
// it. Per-env arrays are contiguous: env i, then time.
#pragma once

#include <cstdint>
#include <vector>

namespace bdrl::agent {

struct EpisodeBatch {
  int n = 0, steps = 0;  // envs, steps T per episode
  int obs_dim = 0, goal_dim = 0, action_dim = 0;
  std::vector<int64_t> episode;  // episode index of each env's episode
  std::vector<float> obs;        // n x (T+1) x obs_dim
  std::vector<float> achieved;   // n x (T+1) x goal_dim
  std::vector<float> goal;       // n x goal_dim
  std::vector<float> action;     // n x T x action_dim, executed (clipped to [-1, 1])
  std::vector<float> reward;     // n x T
  std::vector<char> success;     // n, final step
  std::vector<uint8_t> grasped;  // n, started with the object in the gripper
  // Bayesian mechanism, n x T: where each executed action came from, and its uncertainties
  std::vector<int8_t> source;
  std::vector<float> u_model, u_aleatoric, u_reward;
  // Diagnostics of the mechanism, n x T (0 where not computed; Q is the agent's critic):
  std::vector<float> q_gap;       // Q(s, a_executed) - Q(s, a_pi)
  std::vector<float> bayes_adv;   // the return head's g(a_hat) over a_pi
  std::vector<float> critic_adv;  // Q(s, a_hat) - Q(s, a_pi)
  std::vector<float> noise;       // |a_pi - mu|, the policy's perturbation of its mean action
  std::vector<uint8_t> random;    // a_pi was a uniform random action
  bool has_critic = false;        // q_gap, critic_adv were computed
};

// sum_t r_t of env i's episode, accumulated in double in step order.
inline double EpisodeReturn(const EpisodeBatch& b, int i) {
  double ret = 0.0;
  for (int t = 0; t < b.steps; ++t) ret += b.reward[static_cast<size_t>(i * b.steps + t)];
  return ret;
}

}  // namespace bdrl::agent
