// SAC with TQC critics (Kuznetsov et al. 2020): the truncated targets keep exactly the smallest
// pooled target quantiles, shifted by the entropy term, discounted and clipped; bad settings
// are rejected; the critics learn the quantiles of a random return.
#include <gtest/gtest.h>

#include <algorithm>
#include <stdexcept>
#include <vector>

#include "agent_service/algorithms/actor_critic.h"
#include "agent_service/algorithms/sac.h"
#include "agent_service/algorithms/tqc.h"

namespace bdrl::agent {
namespace {

TEST(TqcTest, TargetsKeepTheSmallestPooledQuantiles) {
  // M = 4 per critic, d = 1: K = 6 of the 8 pooled values. Both dropped values of row 0 come
  // from z2 (the mixture is truncated, not each critic).
  nn::Matrix z1(2, 4), z2(2, 4), targets;
  z1 << 0.5f, -3.0f, -1.0f, 0.25f,  //
      -40.0f, 0.5f, -2.0f, 3.0f;
  z2 << 1.0f, -2.0f, 4.0f, 2.0f,  //
      1.0f, -20.0f, 0.0f, 6.0f;
  const float rewards[] = {-1.0f, 0.0f}, log_prob[] = {0.5f, -2.0f};
  const float alpha = 0.2f, gamma = 0.9f;  // lo = -1 / (1 - gamma) = -10
  TruncatedQuantileTargets(rewards, z1, z2, log_prob, alpha, gamma, 6, false, &targets);
  ASSERT_EQ(targets.rows(), 2);
  ASSERT_EQ(targets.cols(), 6);
  // Row 0: kept -3, -2, -1, 0.25, 0.5, 1; y = -1 + 0.9 (z - 0.2 * 0.5).
  // Row 1: kept -40, -20, -2, 0, 0.5, 1;  y = 0 + 0.9 (z + 0.2 * 2).
  nn::Matrix expected(2, 6);
  expected << -3.79f, -2.89f, -1.99f, -0.865f, -0.64f, -0.19f,  //
      -35.64f, -17.64f, -1.44f, 0.36f, 0.81f, 1.26f;
  for (nn::Index i = 0; i < expected.size(); ++i) {
    EXPECT_NEAR(targets.data()[i], expected.data()[i], 1e-5f) << i;
  }
  // Clipped to [-1/(1-gamma), 0] = [-10, 0]: rewards are in [-1, 0].
  TruncatedQuantileTargets(rewards, z1, z2, log_prob, alpha, gamma, 6, true, &targets);
  expected.row(1) << -10.0f, -10.0f, -1.44f, 0.0f, 0.0f, 0.0f;
  for (nn::Index i = 0; i < expected.size(); ++i) {
    EXPECT_NEAR(targets.data()[i], expected.data()[i], 1e-5f) << i;
  }
}

TEST(TqcTest, TargetsMatchSortingThePooledRow) {
  // The zoo's M = 25, d = 2 (K = 46) on random rows with ties, against std::sort.
  nn::Rng rng(5);
  constexpr int kRows = 16, kM = 25, kKeep = 46;
  nn::Matrix z1(kRows, kM), z2(kRows, kM), targets;
  for (nn::Index i = 0; i < z1.size(); ++i) {
    z1.data()[i] = static_cast<float>(static_cast<int>(nn::Uniform(rng, -20.0f, 20.0f)));
    z2.data()[i] = static_cast<float>(static_cast<int>(nn::Uniform(rng, -20.0f, 20.0f)));
  }
  std::vector<float> rewards(kRows, 0.0f), log_prob(kRows, 0.0f);
  TruncatedQuantileTargets(rewards.data(), z1, z2, log_prob.data(), 0.0f, 1.0f, kKeep, false,
                           &targets);
  for (int b = 0; b < kRows; ++b) {
    std::vector<float> pooled(z1.row(b).data(), z1.row(b).data() + kM);
    pooled.insert(pooled.end(), z2.row(b).data(), z2.row(b).data() + kM);
    std::sort(pooled.begin(), pooled.end());
    for (int i = 0; i < kKeep; ++i) EXPECT_EQ(targets(b, i), pooled[static_cast<size_t>(i)]);
  }
}

TEST(TqcTest, BadQuantileSettingsThrow) {
  const auto make = [](int quantiles, int drop_per_net) {
    SacConfig config;
    config.hidden = {8};
    config.quantiles = quantiles;
    config.drop_per_net = drop_per_net;
    return MakeSacOrTqc(4, 2, config, 1);
  };
  EXPECT_THROW(make(-1, 2), std::invalid_argument);
  EXPECT_THROW(make(25, 25), std::invalid_argument);
  EXPECT_THROW(make(25, -1), std::invalid_argument);
  EXPECT_NO_THROW(make(25, 24));
  EXPECT_NO_THROW(make(1, 0));
  EXPECT_NO_THROW(make(0, 30));  // SAC ignores drop_per_net
  EXPECT_EQ(make(25, 2)->name(), "tqc");
  EXPECT_EQ(make(0, 2)->name(), "sac");
  SacConfig config;
  config.hidden = {8};
  EXPECT_THROW(Tqc(4, 2, config, 1), std::invalid_argument);  // quantiles 0
  config.quantiles = 5;
  EXPECT_THROW(Sac(4, 2, config, 1), std::invalid_argument);  // quantile critics are TQC's
}

// A copy of critic 1 of `sac` (its M quantile outputs), to evaluate it.
nn::Mlp CopyCritic1(Sac& sac, int input_dim, int action_dim) {
  nn::MlpConfig config = CriticConfig(input_dim, action_dim, sac.config().hidden);
  config.layer_sizes.back() = sac.config().quantiles;
  nn::Mlp critic(config);
  const std::vector<nn::NamedTensor> state = sac.State();
  for (const nn::Parameter& p : critic.parameters("critic1.")) {
    const auto it = std::find_if(state.begin(), state.end(),
                                 [&](const nn::NamedTensor& t) { return t.name == p.name; });
    EXPECT_NE(it, state.end()) << p.name;
    if (it != state.end()) *p.value = *it->tensor;
  }
  return critic;
}

TEST(TqcTest, CriticsLearnTheQuantilesOfARandomReward) {
  // gamma = 0 (no clipping): the targets are the rewards, here U(-R, 0) drawn afresh each
  // update whatever (s, a), so quantile m converges to R (tau_m - 1), tau_m = (m + 0.5) / M,
  // for every input. R >> kappa = 1: where all |u| <= kappa the Huber loss is quadratic and its
  // minimiser is the tau-expectile, which lies closer to the mean. The tolerance, 5 % of R,
  // covers the noise of Adam on 64-sample batches: seeds 2-11 were within 2.0.
  constexpr int kIn = 4, kAct = 2, kBatch = 64, kM = 5;
  constexpr float kRange = 50.0f;
  SacConfig config;
  config.hidden = {32, 32};
  config.critic_lr = 3e-3f;
  config.gamma = 0.0f;
  config.clip_target = false;
  config.quantiles = kM;
  config.drop_per_net = 1;
  Tqc sac(kIn, kAct, config, 2);
  nn::Rng rng(9);
  std::vector<float> inputs(kBatch * kIn), next(kBatch * kIn), actions(kBatch * kAct);
  std::vector<float> rewards(kBatch);
  for (auto* v : {&inputs, &next, &actions}) {
    for (float& x : *v) x = nn::Uniform(rng, -1.0f, 1.0f);
  }
  const NormalizedBatch batch{kBatch, inputs.data(), next.data(), actions.data(), rewards.data()};
  for (int update = 0; update < 6000; ++update) {
    for (float& r : rewards) r = nn::Uniform(rng, -kRange, 0.0f);
    sac.Update(batch);
  }
  nn::Matrix sa;
  ConcatInputsActions(inputs.data(), kIn, actions.data(), kAct, kBatch, &sa);
  nn::Mlp critic = CopyCritic1(sac, kIn, kAct);
  const nn::Matrix z = critic.Forward(sa);
  for (int m = 0; m < kM; ++m) {
    const float expected = kRange * ((static_cast<float>(m) + 0.5f) / kM - 1.0f);
    EXPECT_NEAR(z.col(m).mean(), expected, 0.05f * kRange) << "quantile " << m;
  }
}

}  // namespace
}  // namespace bdrl::agent
