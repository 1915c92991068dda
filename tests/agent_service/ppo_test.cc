// PPO: GAE against hand-computed values (with the truncation bootstrap), Gaussian log-probs,
// Evaluate agreeing with Act, and learning the sparse 2-D point-mass task with a 0.1 m radius.
#include "agent_service/algorithms/ppo.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <utility>
#include <vector>

#include "agent_service/point_mass_env.h"
#include "training_loop.h"

namespace bdrl::agent {
namespace {

// T = 3 steps of N = 2 envs, row t * N + i.
const std::vector<float> kRewards = {-1, 0, -1, 0, 0, -1};
const std::vector<float> kValues = {-2, 1, -1.5, 1, -0.5, 1};
const std::vector<float> kLastValues = {-0.2f, 10.0f};  // V(s_T), bootstrapped on truncation

TEST(PpoTest, GaeMatchesHandComputedValues) {
  // gamma 0.9, lambda 0.8 (gamma lambda = 0.72):
  // env 0: delta = (-0.35, 0.05, 0.32); A_2 = 0.32, A_1 = 0.05 + 0.72 A_2, A_0 = -0.35 + 0.72 A_1
  // env 1: delta = (-0.1, -0.1, 7);     A_2 = 7,    A_1 = 4.94,             A_0 = 3.4568
  std::vector<float> adv(6), ret(6);
  ComputeGae(kRewards.data(), kValues.data(), kLastValues.data(), 3, 2, 0.9f, 0.8f, adv.data(),
             ret.data());
  const std::vector<float> expected = {-0.148112f, 3.4568f, 0.2804f, 4.94f, 0.32f, 7.0f};
  for (int j = 0; j < 6; ++j) {
    EXPECT_NEAR(adv[j], expected[j], 1e-5) << j;
    EXPECT_NEAR(ret[j], expected[j] + kValues[j], 1e-5) << j;
  }
}

// ppo.foreign_actions: trace_cut is V-trace with rho = c = 0 on a foreign row: A = 0 and the
// return is V there, and the step before it keeps only its one-step TD error, bootstrapped on
// V of the foreign row's state (the return after the foreign action reaches no advantage).
TEST(PpoTest, GaeCutsTheTraceAtForeignRows) {
  const std::vector<uint8_t> cut = {0, 0, 1, 0, 0, 0};  // env 0, step 1
  std::vector<float> adv(6), ret(6);
  ComputeGae(kRewards.data(), kValues.data(), kLastValues.data(), 3, 2, 0.9f, 0.8f, adv.data(),
             ret.data(), cut.data());
  // env 0: A_2 = 0.32 as without the cut; A_1 = 0; A_0 = delta_0 = -1 + 0.9 (-1.5) + 2 = -0.35.
  const std::vector<float> expected = {-0.35f, 3.4568f, 0.0f, 4.94f, 0.32f, 7.0f};
  for (int j = 0; j < 6; ++j) {
    EXPECT_NEAR(adv[j], expected[j], 1e-5) << j;
    EXPECT_NEAR(ret[j], expected[j] + kValues[j], 1e-5) << j;
  }
  // Rewards after the cut do not move the advantage before it.
  std::vector<float> rewards = kRewards, adv2(6), ret2(6);
  rewards[4] += 5.0f;
  ComputeGae(rewards.data(), kValues.data(), kLastValues.data(), 3, 2, 0.9f, 0.8f, adv2.data(),
             ret2.data(), cut.data());
  EXPECT_EQ(adv2[0], adv[0]);
  EXPECT_NE(adv2[4], adv[4]);
}

TEST(PpoTest, GaeLimitsAreMonteCarloAndTd) {
  std::vector<float> adv(6), ret(6);
  // lambda = 1: R_t = discounted reward-to-go + gamma^(T-t) V(s_T).
  ComputeGae(kRewards.data(), kValues.data(), kLastValues.data(), 3, 2, 0.9f, 1.0f, adv.data(),
             ret.data());
  EXPECT_NEAR(ret[0], -1 + 0.9 * -1 + 0.81 * 0 + 0.729 * -0.2, 1e-5);
  EXPECT_NEAR(ret[1], 0 + 0.9 * 0 + 0.81 * -1 + 0.729 * 10, 1e-5);
  // lambda = 0: A_t = r_t + gamma V(s_{t+1}) - V(s_t); the last step uses V(s_T), not 0.
  ComputeGae(kRewards.data(), kValues.data(), kLastValues.data(), 3, 2, 0.9f, 0.0f, adv.data(),
             ret.data());
  EXPECT_NEAR(adv[4], 0 + 0.9 * -0.2 + 0.5, 1e-6);
  EXPECT_NEAR(adv[5], -1 + 0.9 * 10 - 1, 1e-6);
  EXPECT_NEAR(adv[0], -1 + 0.9 * -1.5 + 2, 1e-6);
}

TEST(PpoTest, LogProbsAreGaussianAndEvaluateAgreesWithAct) {
  Ppo ppo(4, 2, PpoConfig{}, 5);
  const std::vector<float> inputs = {0.1f, -0.3f, 0.7f, 1.0f, -1.0f, 0.2f, 0.0f, 0.5f};
  std::vector<float> mu(4), sample(4), lp_mean(2), lp(2), v(2), lp_eval(2), v_eval(2);
  ppo.Act(inputs.data(), 2, false, mu.data(), lp_mean.data(), v.data());
  ppo.Act(inputs.data(), 2, true, sample.data(), lp.data(), v.data());
  ppo.Evaluate(inputs.data(), sample.data(), 2, lp_eval.data(), v_eval.data());
  const double half_log_two_pi = 0.5 * std::log(2.0 * std::acos(-1.0));
  for (int i = 0; i < 2; ++i) {
    // log_std_init 0: std 1 in both dimensions.
    double expected = 0.0;
    for (int k = 0; k < 2; ++k) {
      const double z = sample[2 * i + k] - mu[2 * i + k];
      expected += -0.5 * z * z - half_log_two_pi;
    }
    EXPECT_NEAR(lp[i], expected, 1e-5);
    EXPECT_NEAR(lp_mean[i], -2.0 * half_log_two_pi, 1e-5);
    EXPECT_FLOAT_EQ(lp_eval[i], lp[i]);
    EXPECT_FLOAT_EQ(v_eval[i], v[i]);
  }
}

// Sparse reward -(d > 0.1) without HER: the policy at initialisation stays put and succeeds
// only where the goal starts within 0.1 m (about 2 %); PPO must find and learn to reach it.
TEST(PpoTest, LearnsSparsePointMassWithLargeThreshold) {
  PointMassConfig task;
  task.num_envs = 16;
  task.threshold = 0.1;
  PointMassEnv env(task);
  Ppo ppo(4, 2, PpoConfig{}, 1);
  testing::OnPolicyLoop loop(env, ppo);
  const auto start = std::chrono::steady_clock::now();
  const double initial = loop.Evaluate(400, 0).success;
  constexpr int kRollouts = 100;  // 100 x 16 envs x 20 steps = 32k env steps
  for (int i = 0; i < kRollouts; ++i) loop.TrainRollout(1000000 + i * task.num_envs);
  const testing::EvalResult eval = loop.Evaluate(400, 0);
  std::printf("ppo: 32000 env steps in %.1f s, eval success %.3f -> %.3f, return %.2f\n",
              testing::SecondsSince(start), initial, eval.success, eval.mean_return);
  EXPECT_LT(initial, 0.1);
  EXPECT_GE(eval.success, 0.9);
}

std::vector<nn::Matrix> TrainedState(uint64_t seed) {
  PointMassConfig task;
  task.num_envs = 4;
  PointMassEnv env(task);
  Ppo ppo(4, 2, PpoConfig{}, seed);
  testing::OnPolicyLoop loop(env, ppo);
  for (int i = 0; i < 3; ++i) loop.TrainRollout(i * task.num_envs);
  std::vector<nn::Matrix> state;
  for (const nn::NamedTensor& t : ppo.State()) {
    // Integer entries (the update counts) as a matrix: small whole numbers, exact in float.
    state.push_back(t.tensor != nullptr ? *t.tensor
                                        : nn::Matrix::Constant(1, 1, static_cast<float>(*t.i64)));
  }
  return state;
}

TEST(PpoTest, SameSeedGivesBitIdenticalTraining) {
  const auto a = TrainedState(3), b = TrainedState(3), c = TrainedState(4);
  ASSERT_EQ(a.size(), b.size());
  bool any_differs = false;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i], b[i]) << i;
    any_differs |= a[i] != c[i];
  }
  EXPECT_TRUE(any_differs);
}

TEST(PpoTest, CheckpointRestoresTheAgent) {
  Ppo trained(4, 2, PpoConfig{}, 1), restored(4, 2, PpoConfig{}, 2);
  const std::vector<float> inputs = {0.1f, -0.3f, 0.7f, 1.0f};
  Rollout r;
  r.num_steps = 1;
  r.num_envs = 1;
  r.inputs = inputs;
  r.actions.resize(2);
  r.log_probs.resize(1);
  r.values.resize(1);
  r.rewards = {-1.0f};
  r.last_values = {-1.0f};
  trained.Act(inputs.data(), 1, true, r.actions.data(), r.log_probs.data(), r.values.data());
  trained.Update(r);
  const std::vector<nn::NamedTensor> from = trained.State(), to = restored.State();
  ASSERT_EQ(from.size(), to.size());
  for (size_t i = 0; i < from.size(); ++i) {
    ASSERT_EQ(from[i].name, to[i].name);
    ASSERT_EQ(from[i].dtype, to[i].dtype);
    if (from[i].tensor != nullptr) {
      *to[i].tensor = *from[i].tensor;  // as nn::LoadTensors would
    } else {
      std::copy(from[i].i64, from[i].i64 + from[i].count, to[i].i64);
    }
  }
  EXPECT_EQ(restored.stats().updates, trained.stats().updates);
  std::vector<float> a(2), b(2), lp(1), v(1), lp2(1), v2(1);
  trained.Act(inputs.data(), 1, false, a.data(), lp.data(), v.data());
  restored.Act(inputs.data(), 1, false, b.data(), lp2.data(), v2.data());
  EXPECT_EQ(a, b);
  EXPECT_EQ(v, v2);
}

// ppo.foreign_actions: a rollout whose every action the Bayesian selector chose gives the
// policy no gradient when excluded (only V learns; log_std moves only by the entropy term,
// here 0), moves the policy when used in the surrogate, and moves neither with trace_cut.
TEST(PpoTest, ForeignActionsAreLeftOutOfTheSurrogate) {
  const std::vector<float> inputs = {0.1f, -0.3f, 0.7f, 1.0f, -0.5f, 0.2f, 0.0f, 0.9f};
  const auto policy_output = [&](Ppo& ppo) {
    std::vector<float> a(4), lp(2), v(2);
    ppo.Act(inputs.data(), 2, false, a.data(), lp.data(), v.data());
    return std::make_pair(a, v);
  };
  std::vector<std::pair<std::vector<float>, std::vector<float>>> before, after;
  for (const char* mode : {"exclude", "surrogate", "trace_cut"}) {
    PpoConfig c;
    c.hidden = {8};
    c.foreign_actions = mode;
    Ppo ppo(4, 2, c, 1);
    Rollout r;
    r.num_steps = 1;
    r.num_envs = 2;
    r.inputs = inputs;
    r.actions = {0.9f, -0.9f, -0.8f, 0.7f};  // not the policy's samples
    r.log_probs.resize(2);
    r.values.resize(2);
    std::vector<float> sampled(4);
    ppo.Act(inputs.data(), 2, true, sampled.data(), r.log_probs.data(), r.values.data());
    ppo.Evaluate(inputs.data(), r.actions.data(), 2, r.log_probs.data(), r.values.data());
    r.rewards = {-1.0f, 0.0f};  // different advantages, so the surrogate has a gradient
    r.last_values = {0.0f, 0.0f};
    r.foreign = {1, 1};
    before.push_back(policy_output(ppo));
    ppo.Update(r);
    after.push_back(policy_output(ppo));
  }
  EXPECT_EQ(after[0].first, before[0].first);    // exclude: mu unchanged
  EXPECT_NE(after[0].second, before[0].second);  // ... V trained
  EXPECT_NE(after[1].first, before[1].first);    // surrogate: mu moved
  EXPECT_EQ(after[2].first, before[2].first);    // trace_cut: mu unchanged
  EXPECT_EQ(after[2].second, before[2].second);  // ... and V too
}

TEST(PpoTest, RejectsMismatchedRollout) {
  Ppo ppo(4, 2, PpoConfig{}, 1);
  Rollout r;
  r.num_steps = 2;
  r.num_envs = 1;
  EXPECT_THROW(ppo.Update(r), std::invalid_argument);
}

}  // namespace
}  // namespace bdrl::agent
