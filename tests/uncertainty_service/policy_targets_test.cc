// The variants' targets from the agent's networks: the bootstrapped return target against a
// hand computation on a hand-built network and episode, the policy action target, and the
// checks every snapshot passes before it is used.
#include "uncertainty_service/policy_targets.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "uncertainty_service/bayesian_network.h"
#include "uncertainty_service/bayesian_trainer.h"
#include "uncertainty_service/hindsight_return_replay.h"

namespace bdrl::uncertainty {
namespace {

constexpr int kObs = 3, kGoal = 3, kAct = 1, kSteps = 4;

// SAC-shaped: actor [6, 2, 2] ([mu, log_std]), twin critics [7, 2, 1]; distinct small weights.
PolicySnapshot TinySnapshot(const std::string& algorithm = "sac") {
  PolicySnapshot s;
  s.run_id = "run";
  s.episode = 10;
  s.counter = 5;
  s.algorithm = algorithm;
  s.gamma = 0.9f;
  const bool gaussian = algorithm == "sac" || algorithm == "tqc";
  s.actor_sizes = {kObs + kGoal, 2, gaussian ? 2 * kAct : kAct};
  s.critic_sizes = {kObs + kGoal + kAct, 2, 1};
  s.num_critics = algorithm == "ddpg" ? 1 : 2;
  s.obs_mean = {0.1, -0.2, 0.3};
  s.obs_std = {0.5, 2.0, 1.0};
  s.goal_mean = {0.0, 0.1, 0.2};
  s.goal_std = {1.0, 0.25, 4.0};
  const int64_t n =
      MlpParameterCount(s.actor_sizes) + s.num_critics * MlpParameterCount(s.critic_sizes);
  for (int64_t i = 0; i < n; ++i) {
    s.params.push_back(0.3f * std::sin(1.7f * static_cast<float>(i) + 0.4f));
  }
  return s;
}

// The MLP of `sizes` from params[*at...] by explicit loops: W row-major (in x out), then b.
std::vector<double> RefMlp(const std::vector<float>& params, size_t* at,
                           const std::vector<int>& sizes, std::vector<double> x, bool tanh_out) {
  for (size_t l = 0; l + 1 < sizes.size(); ++l) {
    const int in = sizes[l], out = sizes[l + 1];
    std::vector<double> y(static_cast<size_t>(out), 0.0);
    for (int j = 0; j < out; ++j) {
      double v = params[*at + static_cast<size_t>(in * out + j)];  // bias after W
      for (int i = 0; i < in; ++i)
        v += x[static_cast<size_t>(i)] * params[*at + static_cast<size_t>(i * out + j)];
      const bool last = l + 2 == sizes.size();
      y[static_cast<size_t>(j)] = last ? (tanh_out ? std::tanh(v) : v) : std::max(v, 0.0);
    }
    *at += static_cast<size_t>(in * out + out);
    x = y;
  }
  return x;
}

std::vector<double> RefInputs(const PolicySnapshot& s, const float* obs, const float* goal) {
  std::vector<double> x;
  for (int j = 0; j < kObs; ++j) {
    x.push_back(std::clamp(
        (obs[j] - s.obs_mean[static_cast<size_t>(j)]) / s.obs_std[static_cast<size_t>(j)], -5.0,
        5.0));
  }
  for (int j = 0; j < kGoal; ++j) {
    x.push_back(std::clamp(
        (goal[j] - s.goal_mean[static_cast<size_t>(j)]) / s.goal_std[static_cast<size_t>(j)], -5.0,
        5.0));
  }
  return x;
}

// pi(s, g) by hand: SAC tanh(mu), DDPG/TD3 the (target) actor's tanh output.
double RefPolicy(const PolicySnapshot& s, const std::vector<double>& x) {
  size_t at = 0;
  const bool gaussian = s.algorithm == "sac" || s.algorithm == "tqc";
  const std::vector<double> out = RefMlp(s.params, &at, s.actor_sizes, x, !gaussian);
  return gaussian ? std::tanh(out[0]) : out[0];
}

// min_j Q'_j(s, pi(s)) by hand.
double RefNextQ(const PolicySnapshot& s, const std::vector<double>& x) {
  size_t at = static_cast<size_t>(MlpParameterCount(s.actor_sizes));
  std::vector<double> sa = x;
  sa.push_back(RefPolicy(s, x));
  double q = std::numeric_limits<double>::infinity();
  for (int j = 0; j < s.num_critics; ++j) {
    q = std::min(q, RefMlp(s.params, &at, s.critic_sizes, sa, false)[0]);
  }
  return q;
}

// A hand-built episode: o_t = (0.1 t, 0.2 - 0.05 t, 0.3 + 0.1 t) = ag_t; ag_3 is the goal
// (reward 0 for t = 2, -1 elsewhere).
rl::Episode HandEpisode() {
  rl::Episode e;
  e.num_steps = kSteps;
  for (int t = 0; t <= kSteps; ++t) {
    const float o[kObs] = {0.1f * static_cast<float>(t), 0.2f - 0.05f * static_cast<float>(t),
                           0.3f + 0.1f * static_cast<float>(t)};
    e.obs.insert(e.obs.end(), o, o + kObs);
    e.achieved.insert(e.achieved.end(), o, o + kObs);
  }
  e.goal = {0.3f, 0.05f, 0.6f};
  for (int t = 0; t < kSteps; ++t) e.action.push_back(-0.5f);
  return e;
}

TEST(PolicyTargetsTest, BootstrappedTargetIsRPlusGammaTwinMinimumAtThePolicysAction) {
  for (const std::string algorithm : {"sac", "td3", "ddpg"}) {
    const PolicySnapshot s = TinySnapshot(algorithm);
    PolicyTargets targets(kObs, kGoal, kAct);
    std::string error;
    ASSERT_EQ(targets.Load(s, "run", &error), SnapshotProblem::kNone) << error;

    HindsightReturnReplay replay(1000, kSteps, kObs, kGoal, kAct, 0.98f);
    const rl::Episode e = HandEpisode();
    replay.Store(e);
    std::mt19937_64 rng(3);
    ReturnBatch batch;
    replay.Sample(16, 0.0, rng, &batch);  // no relabelling: g' = g
    std::vector<float> y(16);
    targets.BootstrappedTargets(batch.next_obs.data(), batch.goal.data(), batch.reward.data(), 16,
                                y.data());
    for (int i = 0; i < 16; ++i) {
      const float* o = &batch.obs[static_cast<size_t>(i * kObs)];
      const int t = static_cast<int>(std::lround(o[0] / 0.1f));
      const float* next = &batch.next_obs[static_cast<size_t>(i * kObs)];
      for (int j = 0; j < kObs; ++j)
        EXPECT_EQ(next[j], e.obs[static_cast<size_t>((t + 1) * kObs + j)]);
      const double r = t + 1 == 3 ? 0.0 : -1.0;  // only ag_3 reaches the goal
      EXPECT_EQ(batch.reward[static_cast<size_t>(i)], r) << "t " << t;
      const double expected = std::clamp(r + 0.9 * RefNextQ(s, RefInputs(s, next, e.goal.data())),
                                         -1.0 / (1.0 - 0.9), 0.0);
      EXPECT_NEAR(y[static_cast<size_t>(i)], expected, 1e-5) << algorithm << " row " << i;
    }
  }
}

TEST(PolicyTargetsTest, BootstrappedTargetIsClippedToTheAgentsRange) {
  PolicySnapshot s = TinySnapshot();
  const size_t actor = static_cast<size_t>(MlpParameterCount(s.actor_sizes));
  const size_t critic = static_cast<size_t>(MlpParameterCount(s.critic_sizes));
  PolicyTargets targets(kObs, kGoal, kAct);
  std::string error;
  const float obs[kObs] = {0.0f, 0.0f, 0.0f}, goal[kGoal] = {1.0f, 1.0f, 1.0f};
  const float reward = -1.0f;
  for (const float bias : {-1000.0f, 1000.0f}) {
    ++s.counter;
    s.params[actor + critic - 1] = bias;  // each critic's output bias
    s.params[actor + 2 * critic - 1] = bias;
    ASSERT_EQ(targets.Load(s, "run", &error), SnapshotProblem::kNone) << error;
    float y = 0.0f;
    targets.BootstrappedTargets(obs, goal, &reward, 1, &y);
    EXPECT_EQ(y, bias < 0 ? -1.0f / (1.0f - 0.9f) : 0.0f);
  }
}

TEST(PolicyTargetsTest, PolicyActionsAreTheDeterministicActorsOnTheAgentsNormalisedInputs) {
  const PolicySnapshot s = TinySnapshot();
  PolicyTargets targets(kObs, kGoal, kAct);
  std::string error;
  ASSERT_EQ(targets.Load(s, "", &error), SnapshotProblem::kNone) << error;
  const float obs[2 * kObs] = {0.5f, -1.0f, 2.0f, 300.0f, 0.0f, -0.1f};
  const float goal[2 * kGoal] = {0.1f, 0.2f, 0.3f, -2.0f, 1.0f, 0.0f};
  float a[2];
  targets.PolicyActions(obs, goal, 2, a);
  for (int i = 0; i < 2; ++i) {
    std::vector<double> x = RefInputs(s, obs + i * kObs, goal + i * kGoal);
    if (i == 1) x[0] = std::clamp((200.0 - 0.1) / 0.5, -5.0, 5.0);  // raw value clipped at 200
    EXPECT_NEAR(a[i], RefPolicy(s, x), 1e-6);
  }
}

TEST(PolicyTargetsTest, BadForeignAndStaleSnapshotsAreRejected) {
  PolicyTargets targets(kObs, kGoal, kAct);
  std::string error;
  const auto check = [&](PolicySnapshot s, SnapshotProblem expected, const std::string& words) {
    EXPECT_EQ(targets.Load(s, "run", &error), expected) << error;
    EXPECT_NE(error.find(words), std::string::npos) << error;
  };
  PolicySnapshot s = TinySnapshot();
  s.params.pop_back();
  check(s, SnapshotProblem::kBadLayout, "parameters");
  s = TinySnapshot();
  s.actor_sizes.front() = 7;
  check(s, SnapshotProblem::kBadLayout, "actor sizes");
  s = TinySnapshot();
  s.critic_sizes.back() = 3;
  check(s, SnapshotProblem::kBadLayout, "critic sizes");
  s = TinySnapshot();
  s.num_critics = 1;
  check(s, SnapshotProblem::kBadLayout, "critics");
  s = TinySnapshot();
  s.goal_std.pop_back();
  check(s, SnapshotProblem::kBadLayout, "normaliser");
  s = TinySnapshot();
  s.algorithm = "ppo";
  check(s, SnapshotProblem::kBadLayout, "ppo");
  s = TinySnapshot();
  s.params[7] = std::numeric_limits<float>::quiet_NaN();
  check(s, SnapshotProblem::kNotFinite, "NaN");
  s = TinySnapshot();
  s.obs_std[1] = 0.0;
  check(s, SnapshotProblem::kNotFinite, "std");
  s = TinySnapshot();
  s.gamma = 1.0f;
  check(s, SnapshotProblem::kNotFinite, "gamma");
  s = TinySnapshot();
  s.run_id = "other";
  check(s, SnapshotProblem::kForeign, "other");
  EXPECT_FALSE(targets.ready());
  ASSERT_EQ(targets.Load(TinySnapshot(), "run", &error), SnapshotProblem::kNone) << error;
  check(TinySnapshot(), SnapshotProblem::kStale, "not newer");
  s = TinySnapshot();
  s.counter = 6;
  EXPECT_EQ(targets.Load(s, "run", &error), SnapshotProblem::kNone) << error;
  EXPECT_EQ(targets.snapshot().counter, 6);
}

// A snapshot whose actor ignores its input: tanh(mu) = 0.5 everywhere.
PolicySnapshot ConstantPolicy() {
  PolicySnapshot s = TinySnapshot();
  std::fill(s.params.begin(), s.params.end(), 0.0f);
  s.params[static_cast<size_t>(MlpParameterCount(s.actor_sizes)) - 2] = std::atanh(0.5f);
  return s;
}

double MeanActionAfterTraining(bool policy_target, bool load_snapshot, bool* fallback) {
  BayesianNetworkConfig nc;
  nc.state_dim = kObs + kGoal;
  nc.action_dim = kAct;
  nc.hidden = {16, 16};
  nc.return_hidden = 8;
  nc.concrete_dropout = false;
  nc.dropout = 0.0f;
  BayesianNetwork net(nc, 1);
  BayesianTrainerConfig tc;
  tc.batch_size = 32;
  tc.buffer_transitions = 1000;
  tc.max_steps = kSteps;
  tc.policy_action_target = policy_target;
  BayesianTrainer trainer(net, kObs, kGoal, tc, 2);
  trainer.AddEpisode(HandEpisode());
  std::string error;
  if (load_snapshot) {
    EXPECT_EQ(trainer.LoadPolicySnapshot(ConstantPolicy(), "", &error), SnapshotProblem::kNone);
  }
  TrainStats stats;
  for (int i = 0; i < 400; ++i) stats = trainer.Update();
  *fallback = stats.action_fallback;
  const ReturnBatch& b = trainer.last_batch();
  nn::Matrix x(b.size, net.input_dim());
  trainer.NormalizeInputs(b.obs.data(), b.goal.data(), b.prev_action.data(), b.size, x.data());
  nn::Rng rng(4);
  net.ForwardPolicy(x, rng);
  return static_cast<double>(net.action().mean());
}

TEST(PolicyTargetsTest, PolicyActionTargetTrainsTheActionHeadTowardThePolicysAction) {
  bool fallback = true;
  // Executed actions are -0.5 everywhere, the snapshot's policy says 0.5.
  EXPECT_NEAR(MeanActionAfterTraining(true, true, &fallback), 0.5, 0.05);
  EXPECT_FALSE(fallback);
  EXPECT_NEAR(MeanActionAfterTraining(false, true, &fallback), -0.5, 0.05);
  EXPECT_FALSE(fallback);
  // Without a snapshot the policy target falls back to the executed action, and says so.
  EXPECT_NEAR(MeanActionAfterTraining(true, false, &fallback), -0.5, 0.05);
  EXPECT_TRUE(fallback);
}

}  // namespace
}  // namespace bdrl::uncertainty
