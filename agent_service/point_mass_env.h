// PointMassEnv: a tiny goal-conditioned VectorEnv for the algorithm tests.
//
// A point in the box [-1, 1]^dim moves by step_size * clip(a, -1, 1) per step (clipped to the
// box). Start and goal are uniform in [-goal_range, goal_range]^dim, drawn from the reset seed.
//   observation   = achieved goal = position (dim values)
//   reward        = -(|p - g| > threshold)    (sparse, as Fetch), or -|p - g| when dense
//   success       = |p - g| < threshold after the step
// Episodes are truncated after max_steps, never terminated. Deterministic from the seeds.
#pragma once

#include <cstdint>
#include <vector>

#include "agent_service/vector_env.h"
#include "rl/goal_reward.h"

namespace bdrl::agent {

struct PointMassConfig {
  int num_envs = 2;
  int dim = 2;              // 2-D or 3-D
  int max_steps = 20;       // truncation horizon T
  double step_size = 0.1;   // displacement per step at |a_k| = 1
  double goal_range = 0.5;  // start and goal uniform in [-goal_range, goal_range]^dim
  double threshold = rl::kGoalDistanceThreshold;  // success radius, as Fetch
  bool dense = false;  // reward -distance instead of -(distance > threshold)
};

class PointMassEnv : public VectorEnv {
 public:
  explicit PointMassEnv(PointMassConfig config);

  const VectorEnvSpec& spec() const override { return spec_; }
  void Reset(const std::vector<int64_t>& seeds, bool record, int64_t episode,
             const std::vector<uint8_t>& grasped) override;
  void Step(const double* actions) override;
  const double* observation(int env) const override { return &position_[Offset(env)]; }
  const double* achieved_goal(int env) const override { return &position_[Offset(env)]; }
  const double* desired_goal(int env) const override { return &goal_[Offset(env)]; }
  double reward(int env) const override { return reward_[static_cast<size_t>(env)]; }
  bool success(int env) const override { return rl::GoalReached(Distance(env), config_.threshold); }
  // The same reward as Step (sparse or dense, same threshold) on float batches.
  rl::RewardFunction reward_function() const override;

 private:
  size_t Offset(int env) const { return static_cast<size_t>(env * config_.dim); }
  double Distance(int env) const;

  PointMassConfig config_;
  VectorEnvSpec spec_;
  std::vector<double> position_, goal_, reward_;
};

}  // namespace bdrl::agent
