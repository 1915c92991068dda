// reward_type dense: DenseRewardEnv over the sparse point-mass task gives, step for step, the
// rewards and the relabelling function of the point mass's own dense mode, and the same
// successes as the sparse env it wraps; dense with Bayes on is refused, naming the key.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "agent_service/agent_options.h"
#include "agent_service/env_adapters.h"
#include "agent_service/point_mass_env.h"

namespace bdrl::agent {
namespace {

TEST(DenseRewardEnvTest, RewardIsMinusTheGoalDistanceAndSuccessIsTheWrappedEnvs) {
  PointMassConfig sparse_config;
  sparse_config.num_envs = 3;
  PointMassConfig dense_config = sparse_config;
  dense_config.dense = true;
  PointMassEnv sparse(sparse_config), reference(dense_config);
  DenseRewardEnv dense(sparse);
  const std::vector<int64_t> seeds = {4, 5, 6};
  dense.Reset(seeds, false, 0, {});
  reference.Reset(seeds, false, 0, {});
  std::vector<double> actions(static_cast<size_t>(3 * sparse.spec().action_dim));
  int sparse_minus_one = 0;
  for (int t = 0; t < sparse_config.max_steps; ++t) {
    for (size_t i = 0; i < actions.size(); ++i)
      actions[i] = std::sin(0.7 * t + static_cast<double>(i));
    dense.Step(actions.data());
    reference.Step(actions.data());
    for (int e = 0; e < 3; ++e) {
      EXPECT_NEAR(dense.reward(e), reference.reward(e), 1e-12);
      EXPECT_LE(dense.reward(e), 0.0);
      EXPECT_EQ(dense.success(e), sparse.success(e));
      sparse_minus_one += sparse.reward(e) == -1.0 ? 1 : 0;
    }
  }
  EXPECT_GT(sparse_minus_one, 0);  // the wrapped env stayed sparse
  // Relabelling uses the dense reward too.
  const float achieved[6] = {0.1f, 0.2f, 0.0f, 0.0f, 0.5f, -0.5f};
  const float goal[6] = {0.1f, 0.2f, 0.3f, 0.4f, 0.5f, -0.5f};
  float got[3], want[3];
  dense.reward_function()(achieved, goal, 3, 2, got);
  reference.reward_function()(achieved, goal, 3, 2, want);
  for (int i = 0; i < 3; ++i) EXPECT_FLOAT_EQ(got[i], want[i]);
  EXPECT_FLOAT_EQ(got[1], -0.5f);
}

TEST(DenseRewardEnvTest, DenseRewardWithBayesIsRefusedNamingTheKey) {
  AgentOptions o;
  o.reward_type = "dense";
  EXPECT_NO_THROW(ValidateAgentOptions(o));
  o.trainer.bayes = true;
  for (const char* type : {"dense", "shaped"}) {
    o.reward_type = type;
    try {
      ValidateAgentOptions(o);
      ADD_FAILURE() << "accepted reward_type " << type << " with bayes on";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("reward_type"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace bdrl::agent
