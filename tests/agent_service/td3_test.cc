// TD3: target policy smoothing clips the noise to +-c and the action to [-1, 1]; the actor and
// all target networks move only every policy_delay critic updates (TD3's delayed
// policy updates).
#include "agent_service/algorithms/td3.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

namespace bdrl::agent {
namespace {

TEST(Td3Test, TargetSmoothingClipsNoiseThenAction) {
  nn::Rng rng(1);
  nn::Matrix a(20000, 2);
  a.col(0).setConstant(0.9f);
  a.col(1).setConstant(-0.2f);
  SmoothTargetActions(10.0f, 0.5f, rng, a);  // sigma >> c: nearly every draw is clipped
  const float lo0 = 0.9f - 0.5f, lo1 = -0.2f - 0.5f, hi1 = -0.2f + 0.5f;  // float arithmetic
  int at_bounds = 0;
  for (nn::Index i = 0; i < a.rows(); ++i) {
    EXPECT_GE(a(i, 0), lo0);
    EXPECT_LE(a(i, 0), 1.0f);  // 0.9 + 0.5 is clipped to the action bound
    EXPECT_GE(a(i, 1), lo1);
    EXPECT_LE(a(i, 1), hi1);
    at_bounds += a(i, 1) == lo1 || a(i, 1) == hi1;
  }
  EXPECT_GT(at_bounds, 19000);
  // sigma 0.2, c 0.5: the noise is N(0, 0.2) with only 1.2 % of draws clipped.
  nn::Matrix b = nn::Matrix::Zero(20000, 1);
  SmoothTargetActions(0.2f, 0.5f, rng, b);
  const double mean = b.mean();
  const double std = std::sqrt((b.array() - mean).square().mean());
  EXPECT_NEAR(mean, 0.0, 0.01);
  EXPECT_NEAR(std, 0.2, 0.01);
  EXPECT_LE(b.cwiseAbs().maxCoeff(), 0.5f);
}

std::map<std::string, nn::Matrix> Snapshot(Td3& td3) {
  std::map<std::string, nn::Matrix> out;
  for (const nn::NamedTensor& t : td3.State()) {
    if (t.tensor != nullptr) out[t.name] = *t.tensor;  // float32 entries: the networks
  }
  return out;
}

// Whether any tensor whose name starts with prefix changed between the snapshots.
bool Changed(const std::map<std::string, nn::Matrix>& before,
             const std::map<std::string, nn::Matrix>& after, const std::string& prefix) {
  for (const auto& [name, value] : before) {
    if (name.rfind(prefix, 0) == 0 && value != after.at(name)) return true;
  }
  return false;
}

TEST(Td3Test, ActorAndTargetsUpdateOnlyEveryPolicyDelaySteps) {
  Td3Config config;
  config.hidden = {16, 16};
  Td3 td3(3, 2, config, 4);
  nn::Rng rng(5);
  std::vector<float> data(32 * (3 + 3 + 2 + 1));
  for (float& x : data) x = nn::Uniform(rng, -1.0f, 1.0f);
  const NormalizedBatch batch{32, data.data(), data.data() + 96, data.data() + 192,
                              data.data() + 256};
  for (int update = 1; update <= 4; ++update) {
    const auto before = Snapshot(td3);
    td3.Update(batch);
    const auto after = Snapshot(td3);
    const bool delayed_step = update % 2 == 0;
    EXPECT_TRUE(Changed(before, after, "critic1.")) << update;
    EXPECT_TRUE(Changed(before, after, "critic2.")) << update;
    EXPECT_EQ(Changed(before, after, "actor."), delayed_step) << update;
    EXPECT_EQ(Changed(before, after, "actor_adam."), delayed_step) << update;
    EXPECT_EQ(Changed(before, after, "actor_target."), delayed_step) << update;
    EXPECT_EQ(Changed(before, after, "critic1_target."), delayed_step) << update;
    EXPECT_EQ(Changed(before, after, "critic2_target."), delayed_step) << update;
  }
  EXPECT_EQ(td3.stats().updates, 4);
}

}  // namespace
}  // namespace bdrl::agent
