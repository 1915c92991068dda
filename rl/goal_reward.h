// The goal-conditioned sparse reward of the Fetch tasks, defined once for the env (bdrl-sim),
// for hindsight relabelling in the replays (agent and bdrl-uncertainty) and for the point-mass
// test task: r(ag, g) = -(||ag - g|| > 0.05), success when ||ag - g|| < 0.05. Header-only and
// without dependencies, so the env library can use it without linking the RL core.
#pragma once

#include <cmath>

namespace bdrl::rl {

// Metres; the Fetch tasks' distance_threshold.
inline constexpr double kGoalDistanceThreshold = 0.05;

// Euclidean distance of two goal vectors, accumulated in double whatever the element type, so
// float replay rows and the env's double goals give the same reward for the same values.
template <typename T>
double GoalDistance(const T* achieved, const T* goal, int goal_dim) {
  double d2 = 0.0;
  for (int k = 0; k < goal_dim; ++k) {
    const double d = static_cast<double>(achieved[k]) - static_cast<double>(goal[k]);
    d2 += d * d;
  }
  return std::sqrt(d2);
}

// -1 while the goal is farther than `threshold`, else 0.
inline double SparseGoalReward(double distance, double threshold = kGoalDistanceThreshold) {
  return distance > threshold ? -1.0 : 0.0;
}

inline bool GoalReached(double distance, double threshold = kGoalDistanceThreshold) {
  return distance < threshold;
}

// SparseGoalReward of n row-major (achieved, goal) pairs of goal_dim values each.
template <typename T, typename R>
void SparseGoalRewards(const T* achieved, const T* goal, int n, int goal_dim, R* reward,
                       double threshold = kGoalDistanceThreshold) {
  for (int i = 0; i < n; ++i) {
    reward[i] = static_cast<R>(SparseGoalReward(
        GoalDistance(achieved + i * goal_dim, goal + i * goal_dim, goal_dim), threshold));
  }
}

// The dense variant of the same tasks (gymnasium-robotics' reward_type "dense"): r = -||ag - g||,
// for n row-major pairs. Success is unchanged (GoalReached).
template <typename T, typename R>
void DenseGoalRewards(const T* achieved, const T* goal, int n, int goal_dim, R* reward) {
  for (int i = 0; i < n; ++i) {
    reward[i] =
        static_cast<R>(-GoalDistance(achieved + i * goal_dim, goal + i * goal_dim, goal_dim));
  }
}

}  // namespace bdrl::rl
