#include "agent_service/point_mass_env.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "common/nn/rng.h"
#include "rl/goal_reward.h"

namespace bdrl::agent {
namespace {

double Reward(double distance, double threshold, bool dense) {
  if (dense) return -distance;
  return rl::SparseGoalReward(distance, threshold);
}

}  // namespace

PointMassEnv::PointMassEnv(PointMassConfig config) : config_(config) {
  if (config_.num_envs < 1 || config_.dim < 1 || config_.max_steps < 1) {
    throw std::invalid_argument("PointMassEnv: num_envs, dim and max_steps must be >= 1");
  }
  spec_.task = "PointMass";
  spec_.num_envs = config_.num_envs;
  spec_.obs_dim = config_.dim;
  spec_.goal_dim = config_.dim;
  spec_.action_dim = config_.dim;
  spec_.max_steps = config_.max_steps;
  const auto n = static_cast<size_t>(config_.num_envs * config_.dim);
  position_.assign(n, 0.0);
  goal_.assign(n, 0.0);
  reward_.assign(static_cast<size_t>(config_.num_envs), 0.0);
}

void PointMassEnv::Reset(const std::vector<int64_t>& seeds, bool /*record*/, int64_t /*episode*/,
                         const std::vector<uint8_t>& grasped) {
  if (static_cast<int>(seeds.size()) != config_.num_envs) {
    throw std::invalid_argument("PointMassEnv::Reset: one seed per env required");
  }
  for (uint8_t g : grasped) {
    if (g != 0) throw std::invalid_argument("PointMassEnv has no object to start grasped");
  }
  const auto r = static_cast<float>(config_.goal_range);
  for (int i = 0; i < config_.num_envs; ++i) {
    nn::Rng rng(static_cast<uint64_t>(seeds[static_cast<size_t>(i)]));
    for (int k = 0; k < config_.dim; ++k)
      position_[Offset(i) + static_cast<size_t>(k)] = nn::Uniform(rng, -r, r);
    for (int k = 0; k < config_.dim; ++k)
      goal_[Offset(i) + static_cast<size_t>(k)] = nn::Uniform(rng, -r, r);
    reward_[static_cast<size_t>(i)] = 0.0;
  }
}

void PointMassEnv::Step(const double* actions) {
  for (int i = 0; i < config_.num_envs; ++i) {
    for (int k = 0; k < config_.dim; ++k) {
      const size_t j = Offset(i) + static_cast<size_t>(k);
      const double a = std::clamp(actions[j], -1.0, 1.0);
      position_[j] = std::clamp(position_[j] + config_.step_size * a, -1.0, 1.0);
    }
    reward_[static_cast<size_t>(i)] = Reward(Distance(i), config_.threshold, config_.dense);
  }
}

double PointMassEnv::Distance(int env) const {
  return rl::GoalDistance(&position_[Offset(env)], &goal_[Offset(env)], config_.dim);
}

rl::RewardFunction PointMassEnv::reward_function() const {
  const double threshold = config_.threshold;
  const bool dense = config_.dense;
  return [threshold, dense](const float* achieved, const float* goal, int n, int goal_dim,
                            float* reward) {
    for (int i = 0; i < n; ++i) {
      const double d = rl::GoalDistance(achieved + i * goal_dim, goal + i * goal_dim, goal_dim);
      reward[i] = static_cast<float>(Reward(d, threshold, dense));
    }
  };
}

}  // namespace bdrl::agent
