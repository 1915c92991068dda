// SAC: log pi(a|s) of the tanh-squashed Gaussian against the change-of-variables density and a
// Monte-Carlo histogram, finite log-probs at saturated actions (|a| -> 1), the temperature.
#include "agent_service/algorithms/sac.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace bdrl::agent {
namespace {

constexpr int kIn = 2;

// Makes the actor output the constant [mu, log_std] by zeroing its last layer's weights.
void SetConstantPolicy(Sac& sac, float mu, float log_std) {
  for (const nn::NamedTensor& t : sac.State()) {
    if (t.name == "actor.layer3.weight") t.tensor->setZero();
    if (t.name == "actor.layer3.bias") *t.tensor << mu, log_std;
  }
}

TEST(SacTest, LogProbMatchesChangeOfVariablesAndHistogram) {
  const float mu = 0.5f, log_std = std::log(1.5f);  // wide: the tanh density is bimodal
  Sac sac(kIn, 1, SacConfig{}, 11);
  SetConstantPolicy(sac, mu, log_std);
  constexpr int kRows = 1000, kRepeats = 200, kBins = 40;
  const std::vector<float> inputs(kRows * kIn, 0.3f);
  std::vector<float> actions(kRows), log_probs(kRows);
  std::vector<double> counts(kBins, 0.0), density_sum(kBins, 0.0);
  const double sigma = 1.5, half_log_two_pi = 0.5 * std::log(2.0 * std::acos(-1.0));
  for (int rep = 0; rep < kRepeats; ++rep) {
    sac.Sample(inputs.data(), kRows, actions.data(), log_probs.data());
    for (int i = 0; i < kRows; ++i) {
      const double a = actions[i];
      ASSERT_TRUE(std::isfinite(log_probs[i]));
      // p(a) = N(atanh a; mu, sigma) / (1 - a^2); atanh loses precision as |a| -> 1.
      if (std::fabs(a) < 0.99) {
        const double z = (std::atanh(a) - mu) / sigma;
        const double expected =
            -0.5 * z * z - std::log(sigma) - half_log_two_pi - std::log(1.0 - a * a);
        EXPECT_NEAR(log_probs[i], expected, 2e-3) << "a = " << a;
      }
      const int bin = std::min(kBins - 1, static_cast<int>((a + 1.0) / 2.0 * kBins));
      counts[bin] += 1.0;
      density_sum[bin] += std::exp(log_probs[i]);
    }
  }
  // Histogram density count / (N width) against the mean reported density in each bin.
  const double n = kRows * kRepeats, width = 2.0 / kBins;
  int checked = 0;
  for (int b = 1; b + 1 < kBins; ++b) {  // the edge bins hold the steep density near +-1
    if (counts[b] < 2000) continue;
    const double histogram = counts[b] / (n * width);
    EXPECT_NEAR(density_sum[b] / counts[b], histogram, 0.05 * histogram) << "bin " << b;
    ++checked;
  }
  EXPECT_GE(checked, 20);
}

TEST(SacTest, SaturatedActionsHaveFiniteLogProbs) {
  Sac sac(kIn, 1, SacConfig{}, 12);
  SetConstantPolicy(sac, 30.0f, -3.0f);  // tanh(u) rounds to exactly 1 in float
  std::vector<float> inputs(64 * kIn, 0.0f), actions(64), log_probs(64);
  sac.Sample(inputs.data(), 64, actions.data(), log_probs.data());
  for (int i = 0; i < 64; ++i) {
    EXPECT_EQ(actions[i], 1.0f);
    EXPECT_TRUE(std::isfinite(log_probs[i]));
  }
  std::vector<float> mean(64);
  sac.Act(inputs.data(), 64, false, mean.data());
  EXPECT_EQ(mean[0], 1.0f);  // the deterministic action is tanh(mu)
}

NormalizedBatch RandomBatch(int n, int in, int k, std::vector<float>* storage) {
  nn::Rng rng(3);
  storage->resize(static_cast<size_t>(n * (2 * in + k + 1)));
  for (float& x : *storage) x = nn::Uniform(rng, -1.0f, 1.0f);
  float* p = storage->data();
  for (int i = 0; i < n; ++i) p[n * (2 * in + k) + i] = -1.0f;  // rewards
  return {n, p, p + n * in, p + 2 * n * in, p + n * (2 * in + k)};
}

TEST(SacTest, TemperatureFallsWhileEntropyIsAboveTarget) {
  SacConfig config;
  config.hidden = {32, 32};
  Sac sac(kIn, 2, config, 13);
  std::vector<float> storage;
  const NormalizedBatch batch = RandomBatch(64, kIn, 2, &storage);
  for (int i = 0; i < 20; ++i) sac.Update(batch);
  // The initial policy (std about 1) has entropy far above the target -2.
  EXPECT_GT(sac.stats().entropy, -2.0);
  EXPECT_LT(sac.alpha(), 1.0f);
  EXPECT_NEAR(sac.stats().alpha, std::exp(-19 * 1e-3), 2e-3);  // Adam moves lr per step
}

TEST(SacTest, FixedTemperatureStays) {
  SacConfig config;
  config.hidden = {32, 32};
  config.learn_alpha = false;
  config.initial_alpha = 0.05f;
  Sac sac(kIn, 2, config, 14);
  std::vector<float> storage;
  const NormalizedBatch batch = RandomBatch(64, kIn, 2, &storage);
  for (int i = 0; i < 5; ++i) sac.Update(batch);
  EXPECT_FLOAT_EQ(sac.alpha(), 0.05f);
  EXPECT_FLOAT_EQ(static_cast<float>(sac.stats().alpha), 0.05f);
}

TEST(SacTest, RandomEpsReplacesThatFractionOfExploringActions) {
  // A near-deterministic policy at tanh(0.5): any action far from it is a uniform replacement.
  SacConfig config;
  config.random_eps = 0.3f;
  Sac sac(kIn, 1, config, 13);
  SetConstantPolicy(sac, 0.5f, -15.0f);
  constexpr int kRows = 20000;
  const std::vector<float> inputs(kRows * kIn, 0.3f);
  std::vector<float> actions(kRows);
  sac.Act(inputs.data(), kRows, true, actions.data());
  int replaced = 0;
  for (float a : actions) {
    ASSERT_GE(a, -1.0f);
    ASSERT_LE(a, 1.0f);
    replaced += std::fabs(a - std::tanh(0.5f)) > 1e-3f;
  }
  EXPECT_NEAR(replaced / static_cast<double>(kRows), 0.3, 0.015);
  sac.Act(inputs.data(), kRows, false, actions.data());  // evaluation: never replaced
  for (float a : actions) EXPECT_NEAR(a, std::tanh(0.5f), 1e-6f);

  // random_eps 0 (the default) draws nothing extra: exploring actions are exactly the policy's
  // samples, twice in a row (the random stream stays aligned).
  Sac a(kIn, 1, SacConfig{}, 17), b(kIn, 1, SacConfig{}, 17);
  std::vector<float> x(64), y(64), log_probs(64);
  for (int rep = 0; rep < 2; ++rep) {
    a.Act(inputs.data(), 64, true, x.data());
    b.Sample(inputs.data(), 64, y.data(), log_probs.data());
    EXPECT_EQ(x, y);
  }
}

}  // namespace
}  // namespace bdrl::agent
