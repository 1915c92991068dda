// PointMassEnv: deterministic from its seeds, actions clipped, reward_function() agrees with
// the reward of Step (sparse and dense), truncation only.
#include "agent_service/point_mass_env.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace bdrl::agent {
namespace {

double Distance(const PointMassEnv& env, int i) {
  double d2 = 0.0;
  for (int k = 0; k < env.spec().goal_dim; ++k) {
    const double d = env.achieved_goal(i)[k] - env.desired_goal(i)[k];
    d2 += d * d;
  }
  return std::sqrt(d2);
}

TEST(PointMassEnvTest, SameSeedsSameEpisodes) {
  PointMassConfig config;
  config.dim = 3;
  PointMassEnv a(config), b(config);
  a.Reset({7, 8}, false, 0, {});
  b.Reset({7, 8}, false, 0, {});
  EXPECT_EQ(a.spec().obs_dim, 3);
  EXPECT_EQ(a.spec().action_dim, 3);
  for (int i = 0; i < 2; ++i) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(a.observation(i)[k], b.observation(i)[k]);
      EXPECT_EQ(a.desired_goal(i)[k], b.desired_goal(i)[k]);
      EXPECT_LE(std::fabs(a.desired_goal(i)[k]), config.goal_range);
    }
  }
  EXPECT_NE(a.desired_goal(0)[0], a.desired_goal(1)[0]);
}

TEST(PointMassEnvTest, ActionsAreClippedDisplacements) {
  PointMassConfig config;
  config.num_envs = 1;
  PointMassEnv env(config);
  env.Reset({3}, false, 0, {});
  const double x0 = env.observation(0)[0], y0 = env.observation(0)[1];
  const std::vector<double> action = {5.0, -0.5};
  env.Step(action.data());
  EXPECT_NEAR(env.observation(0)[0], x0 + 0.1, 1e-12);
  EXPECT_NEAR(env.observation(0)[1], y0 - 0.05, 1e-12);
}

TEST(PointMassEnvTest, RewardFunctionMatchesStep) {
  for (bool dense : {false, true}) {
    PointMassConfig config;
    config.num_envs = 4;
    config.threshold = 0.2;  // large enough that some steps succeed
    config.dense = dense;
    PointMassEnv env(config);
    const rl::RewardFunction reward = env.reward_function();
    env.Reset({1, 2, 3, 4}, false, 0, {});
    int successes = 0;
    for (int t = 0; t < config.max_steps; ++t) {
      std::vector<double> actions;
      for (int i = 0; i < 4; ++i) {  // move towards the goal
        for (int k = 0; k < 2; ++k) {
          actions.push_back(10.0 * (env.desired_goal(i)[k] - env.achieved_goal(i)[k]));
        }
      }
      env.Step(actions.data());
      for (int i = 0; i < 4; ++i) {
        std::vector<float> ag(env.achieved_goal(i), env.achieved_goal(i) + 2);
        std::vector<float> g(env.desired_goal(i), env.desired_goal(i) + 2);
        float r = 1.0f;
        reward(ag.data(), g.data(), 1, 2, &r);
        const double d = Distance(env, i);
        EXPECT_NEAR(r, env.reward(i), 1e-6);
        EXPECT_NEAR(env.reward(i), dense ? -d : (d > 0.2 ? -1.0 : 0.0), 1e-12);
        EXPECT_EQ(env.success(i), d < 0.2);
        successes += env.success(i);
      }
    }
    EXPECT_GT(successes, 0);
  }
}

}  // namespace
}  // namespace bdrl::agent
