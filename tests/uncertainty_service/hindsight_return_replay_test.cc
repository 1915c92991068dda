// The service's replay relabels exactly as the agent's EpisodeReplayBuffer (same rows for the
// same rng), goals come from ag_{t+1..T}, and G_t / a_{t-1} belong to the sampled transition.
#include "uncertainty_service/hindsight_return_replay.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "uncertainty_service/synthetic_episodes.h"

namespace bdrl::uncertainty {
namespace {

constexpr int kSteps = 50, kObs = 10, kGoal = 3, kAct = 4;
constexpr float kGamma = 0.98f;

class HindsightReturnReplayTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::mt19937_64 rng(9);
    for (int i = 0; i < 5; ++i)
      episodes_.push_back(synthetic::RandomEpisode(kSteps, kObs, kAct, rng));
    for (const auto& e : episodes_) {
      agent_.Store(e);
      service_.Store(e);
    }
  }
  std::vector<rl::Episode> episodes_;
  rl::EpisodeReplayBuffer agent_{10000, kSteps, kObs, kGoal, kAct};
  HindsightReturnReplay service_{10000, kSteps, kObs, kGoal, kAct, kGamma};
};

TEST_F(HindsightReturnReplayTest, SampleEqualsTheAgentsRelabellingBitForBit) {
  std::mt19937_64 rng_a(123), rng_s(123);
  rl::TransitionBatch a;
  ReturnBatch s;
  for (int round = 0; round < 3; ++round) {
    agent_.Sample(256, 0.8, rng_a, &a);
    service_.Sample(256, 0.8, rng_s, &s);
    EXPECT_EQ(a.obs, s.obs);
    EXPECT_EQ(a.goal, s.goal);
    EXPECT_EQ(a.action, s.action);
    EXPECT_EQ(a.reward, s.reward);
  }
  std::vector<float> obs_a, goal_a, obs_s, goal_s;
  agent_.RelabelledInputs(episodes_[2], 0.8, rng_a, &obs_a, &goal_a);
  service_.RelabelledInputs(episodes_[2], 0.8, rng_s, &obs_s, &goal_s);
  EXPECT_EQ(obs_a, obs_s);
  EXPECT_EQ(goal_a, goal_s);
}

TEST_F(HindsightReturnReplayTest, EnergyPrioritisedDrawsEqualTheAgentsToo) {
  rl::EpisodeReplayBuffer agent{10000, kSteps, kObs, kGoal, kAct};
  HindsightReturnReplay service{10000, kSteps, kObs, kGoal, kAct, kGamma};
  const rl::EnergyPriority ebp{0.7, 0.5, 0.04};
  agent.set_energy_priority(ebp);
  service.set_energy_priority(ebp);
  for (const auto& e : episodes_) {
    agent.Store(e);
    service.Store(e);
  }
  std::mt19937_64 rng_a(321), rng_s(321), rng_u(321);
  rl::TransitionBatch a, uniform;
  ReturnBatch s;
  agent.Sample(512, 0.8, rng_a, &a);
  service.Sample(512, 0.8, rng_s, &s);
  EXPECT_EQ(a.obs, s.obs);
  EXPECT_EQ(a.goal, s.goal);
  EXPECT_EQ(a.reward, s.reward);
  agent_.Sample(512, 0.8, rng_u, &uniform);  // the fixture's buffer draws uniformly
  EXPECT_NE(a.obs, uniform.obs);
}

TEST_F(HindsightReturnReplayTest, GoalsComeFromFutureAchievedGoalsAndReturnsMatch) {
  std::mt19937_64 rng(5);
  ReturnBatch s;
  service_.Sample(2000, 0.8, rng, &s);
  int relabelled = 0;
  for (int i = 0; i < s.size; ++i) {
    // Find the transition (episode, t) by its observation (values are distinct).
    int ep = -1, t = -1;
    for (size_t e = 0; e < episodes_.size() && ep < 0; ++e) {
      for (int j = 0; j < kSteps; ++j) {
        if (episodes_[e].obs[static_cast<size_t>(j * kObs)] ==
            s.obs[static_cast<size_t>(i * kObs)]) {
          ep = static_cast<int>(e), t = j;
          break;
        }
      }
    }
    ASSERT_GE(ep, 0);
    const rl::Episode& e = episodes_[static_cast<size_t>(ep)];
    const float* g = &s.goal[static_cast<size_t>(i * kGoal)];
    auto same = [&](const float* v) { return v[0] == g[0] && v[1] == g[1] && v[2] == g[2]; };
    int future = -1;
    for (int j = t + 1; j <= kSteps; ++j) {
      if (same(&e.achieved[static_cast<size_t>(j * kGoal)])) future = j;
    }
    ASSERT_TRUE(future > t || same(e.goal.data())) << "goal not from ag_{t+1..T} nor g";
    if (!same(e.goal.data())) ++relabelled;
    // a_{t-1}, zeros at t = 0.
    for (int k = 0; k < kAct; ++k) {
      const float expected = t == 0 ? 0.0f : e.action[static_cast<size_t>((t - 1) * kAct + k)];
      ASSERT_EQ(s.prev_action[static_cast<size_t>(i * kAct + k)], expected);
    }
    // G_t = sum_j gamma^{j-t} r(ag_{j+1}, g').
    double g_t = 0.0, discount = 1.0;
    for (int j = t; j < kSteps; ++j) {
      const float* ag = &e.achieved[static_cast<size_t>((j + 1) * kGoal)];
      float r = 0.0f;
      rl::FetchSparseReward(ag, g, 1, kGoal, &r);
      g_t += discount * r;
      discount *= kGamma;
    }
    ASSERT_NEAR(s.return_to_go[static_cast<size_t>(i)], g_t, 1e-4);
  }
  EXPECT_NEAR(relabelled / 2000.0, 0.8, 0.04);
}

}  // namespace
}  // namespace bdrl::uncertainty
