// Episode messages from a hand-built EpisodeBatch: the summary's return, success, means of the
// uncertainties and of the Bayesian-action indicator, labels and counters; the data's per-step
// rows of one env.
#include "agent_service/episode_messages.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "rl/action_selector.h"

namespace bdrl::agent {
namespace {

// Two envs, T = 2 steps, 1-D observations, 3-D goals, 1-D actions; env 1's values are env 0's
// plus 10 where they differ.
EpisodeBatch TwoEnvBatch() {
  EpisodeBatch b;
  b.n = 2;
  b.steps = 2;
  b.obs_dim = 1;
  b.goal_dim = 3;
  b.action_dim = 1;
  b.episode = {6, 7};
  b.obs = {0, 1, 2, 10, 11, 12};
  b.achieved = {0, 0, 0, 1, 1, 1, 2, 2, 2, 10, 10, 10, 11, 11, 11, 12, 12, 12};
  b.goal = {5, 6, 7, 15, 16, 17};
  b.action = {0.5f, -0.5f, 0.25f, -0.25f};
  b.reward = {-1, 0, -1, -1};
  b.success = {1, 0};
  b.grasped = {0, 1};
  b.source = {rl::kSourceBayes, rl::kSourcePolicy, rl::kSourceBayes, rl::kSourceBayes};
  b.u_model = {1, 3, 0, 0};
  b.u_aleatoric = {0.5f, 0.5f, 0, 0};
  b.u_reward = {0, 4, 0, 0};
  return b;
}

TEST(EpisodeMessagesTest, SummaryAveragesOverTheSteps) {
  const EpisodeBatch b = TwoEnvBatch();
  const EpisodeLabels labels{"run", "PointMass", "td3", true, 9};
  const episode_summary_t s0 = MakeEpisodeSummary(b, 0, false, labels, 40, 1.5, 123);
  EXPECT_EQ(s0.run_id, "run");
  EXPECT_EQ(s0.task, "PointMass");
  EXPECT_EQ(s0.algorithm, "td3");
  EXPECT_TRUE(s0.bayes);
  EXPECT_EQ(s0.seed, 9);
  EXPECT_EQ(s0.utime, 123);
  EXPECT_EQ(s0.episode, 6);
  EXPECT_EQ(s0.env_id, 0);
  EXPECT_FALSE(s0.evaluation);
  EXPECT_EQ(s0.episode_return, -1.0);
  EXPECT_TRUE(s0.success);
  EXPECT_EQ(s0.length, 2);
  EXPECT_EQ(s0.env_steps, 40);
  EXPECT_EQ(s0.wall_time_s, 1.5);
  EXPECT_EQ(s0.mean_u_model, 2.0);
  EXPECT_EQ(s0.mean_u_aleatoric, 0.5);
  EXPECT_EQ(s0.mean_u_reward, 2.0);
  EXPECT_EQ(s0.bayes_action_fraction, 0.5);
  EXPECT_FALSE(s0.grasped_start);
  const episode_summary_t s1 = MakeEpisodeSummary(b, 1, true, labels, 40, 1.5, 123);
  EXPECT_EQ(s1.episode, 7);
  EXPECT_EQ(s1.env_id, 1);
  EXPECT_TRUE(s1.evaluation);
  EXPECT_EQ(s1.episode_return, -2.0);
  EXPECT_FALSE(s1.success);
  EXPECT_EQ(s1.bayes_action_fraction, 1.0);
  EXPECT_EQ(s1.mean_u_model, 0.0);
  EXPECT_TRUE(s1.grasped_start);
  EXPECT_EQ(EpisodeReturn(b, 1), -2.0);
}

TEST(EpisodeMessagesTest, DiagnosticsAverageOverTheBayesianSteps) {
  EpisodeBatch b;
  b.n = 1;
  b.steps = 4;
  b.obs_dim = b.action_dim = 1;
  b.goal_dim = 3;
  b.episode = {0};
  b.obs.assign(5, 0.0f);
  b.achieved.assign(15, 0.0f);
  b.goal.assign(3, 0.0f);
  b.action.assign(4, 0.0f);
  b.reward.assign(4, -1.0f);
  b.success = {0};
  b.grasped = {0};
  b.u_model = b.u_aleatoric = b.u_reward = {0, 0, 0, 0};
  b.source = {rl::kSourceBayes, rl::kSourcePolicy, rl::kSourceBayes, rl::kSourceBayes};
  b.q_gap = {-1.0f, 0.0f, 0.5f, -2.5f};
  b.random = {1, 1, 0, 0};
  b.noise = {2.0f, 2.0f, 0.5f, 0.5f};      // mean 1.25 over all steps, 1.0 over the Bayesian ones
  b.bayes_adv = {0.1f, 0.2f, 0.3f, 0.0f};  // 0: not scored (warming up)
  b.critic_adv = {-3.0f, -2.0f, -1.0f, 9.0f};
  b.has_critic = true;
  const episode_summary_t s = MakeEpisodeSummary(b, 0, false, {"r", "t", "sac", true, 1}, 0, 0, 0);
  EXPECT_DOUBLE_EQ(s.bayes_q_gap, -1.0);  // (-1 + 0.5 - 2.5) / 3
  EXPECT_DOUBLE_EQ(s.bayes_replaced_random, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(s.bayes_replaced_noise, 1.0 / 1.25);
  EXPECT_DOUBLE_EQ(s.bayes_rank_corr, 1.0);  // the three scored steps rise together
  EXPECT_DOUBLE_EQ(s.bayes_action_fraction, 0.75);
}

TEST(EpisodeMessagesTest, SpearmanCorrelationRanksWithTies) {
  EXPECT_DOUBLE_EQ(SpearmanCorrelation({1, 2, 3, 4}, {10, 20, 30, 45}), 1.0);
  EXPECT_DOUBLE_EQ(SpearmanCorrelation({1, 2, 3, 4}, {4, 3, 2, 1}), -1.0);
  EXPECT_DOUBLE_EQ(SpearmanCorrelation({1, 2}, {1, 2}), 0.0);        // too few pairs
  EXPECT_DOUBLE_EQ(SpearmanCorrelation({1, 2, 3}, {5, 5, 5}), 0.0);  // constant
  // Ranks x: 0 1 2 3, y (ties at 1 and 2 share 1.5): 0 1.5 1.5 3.
  // Pearson of the ranks: 4.5 / sqrt(5 * 4.5).
  EXPECT_NEAR(SpearmanCorrelation({1, 2, 3, 4}, {0, 7, 7, 9}), 4.5 / std::sqrt(5.0 * 4.5), 1e-12);
}

TEST(EpisodeMessagesTest, DataHoldsOneEnvsRows) {
  const EpisodeBatch b = TwoEnvBatch();
  const episode_data_t d = MakeEpisodeData(b, 1, "run", 99);
  EXPECT_EQ(d.utime, 99);
  EXPECT_EQ(d.run_id, "run");
  EXPECT_EQ(d.episode, 7);
  EXPECT_EQ(d.env_id, 1);
  EXPECT_EQ(d.num_steps, 2);
  EXPECT_EQ(d.num_states, 3);
  EXPECT_EQ(d.obs_dim, 1);
  EXPECT_EQ(d.action_dim, 1);
  ASSERT_EQ(d.observation.size(), 3u);
  EXPECT_EQ(d.observation[2], std::vector<float>{12});
  ASSERT_EQ(d.achieved_goal.size(), 3u);
  EXPECT_EQ(d.achieved_goal[0], (std::vector<float>{10, 10, 10}));
  EXPECT_EQ(d.desired_goal[0], 15);
  EXPECT_EQ(d.desired_goal[2], 17);
  ASSERT_EQ(d.action.size(), 2u);
  EXPECT_EQ(d.action[0], std::vector<float>{0.25f});
  EXPECT_EQ(d.action[1], std::vector<float>{-0.25f});
  EXPECT_EQ(d.reward, (std::vector<float>{-1, -1}));
  EXPECT_EQ(d.source, (std::vector<int8_t>{rl::kSourceBayes, rl::kSourceBayes}));
  EXPECT_EQ(d.u_model, (std::vector<float>{0, 0}));
  const episode_data_t d0 = MakeEpisodeData(b, 0, "run", 99);
  EXPECT_EQ(d0.u_reward, (std::vector<float>{0, 4}));
  EXPECT_EQ(d0.observation[1], std::vector<float>{1});
}

}  // namespace
}  // namespace bdrl::agent
