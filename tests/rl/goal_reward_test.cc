// The one goal reward: -(d > 0.05), success d < 0.05, the same for float replay rows and the
// env's double goals; the replay's default reward is this rule.
#include "rl/goal_reward.h"

#include <gtest/gtest.h>

#include <vector>

#include "rl/replay_buffer.h"

namespace bdrl::rl {
namespace {

TEST(GoalRewardTest, SparseRewardAndSuccessAroundTheThreshold) {
  EXPECT_DOUBLE_EQ(kGoalDistanceThreshold, 0.05);
  EXPECT_EQ(SparseGoalReward(0.0), 0.0);
  EXPECT_EQ(SparseGoalReward(0.049), 0.0);
  EXPECT_EQ(SparseGoalReward(0.05), 0.0);  // strictly farther than the threshold is -1
  EXPECT_EQ(SparseGoalReward(0.051), -1.0);
  EXPECT_TRUE(GoalReached(0.049));
  EXPECT_FALSE(GoalReached(0.05));
  EXPECT_EQ(SparseGoalReward(0.2, 0.3), 0.0);  // another threshold (the point-mass task)
}

TEST(GoalRewardTest, DistanceIsEuclideanInDouble) {
  const double a[3] = {1.0, 2.0, 2.0}, b[3] = {0.0, 0.0, 0.0};
  EXPECT_DOUBLE_EQ(GoalDistance(a, b, 3), 3.0);
  const float af[3] = {1.0f, 2.0f, 2.0f}, bf[3] = {0.0f, 0.0f, 0.0f};
  EXPECT_EQ(GoalDistance(af, bf, 3), GoalDistance(a, b, 3));
}

TEST(GoalRewardTest, ReplayDefaultRewardIsTheGoalReward) {
  // Pairs just inside, on and just outside the threshold, in float and double.
  const std::vector<float> achieved = {0.0f, 0.0f, 0.0f, 0.03f, 0.04f, 0.0f, 0.0f, 0.0501f, 0.0f};
  const std::vector<float> goal(9, 0.0f);
  std::vector<float> replay(3), batch(3);
  FetchSparseReward(achieved.data(), goal.data(), 3, 3, replay.data());
  SparseGoalRewards(achieved.data(), goal.data(), 3, 3, batch.data());
  EXPECT_EQ(replay, batch);
  EXPECT_EQ(replay[0], 0.0f);
  EXPECT_EQ(replay[2], -1.0f);
  const std::vector<double> achieved_d(achieved.begin(), achieved.end());
  const std::vector<double> goal_d(goal.begin(), goal.end());
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(static_cast<double>(replay[static_cast<size_t>(i)]),
              SparseGoalReward(GoalDistance(&achieved_d[static_cast<size_t>(3 * i)],
                                            &goal_d[static_cast<size_t>(3 * i)], 3)));
  }
}

}  // namespace
}  // namespace bdrl::rl
