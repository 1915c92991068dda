// The selector: empirical acceptance on a two-candidate case equals the analytic
// Metropolis-Hastings probability; the temperature anneals from tau_start toward tau_end.
#include "uncertainty_service/metropolis_hastings_selector.h"

#include <gtest/gtest.h>

#include <cmath>

namespace bdrl::uncertainty {
namespace {

TEST(MetropolisHastingsSelectorTest, TwoCandidateAcceptanceMatchesAnalyticProbability) {
  nn::Rng rng(42);
  const int trials = 200000;  // binomial std of the rate ~0.0011, well inside 2 %
  for (const float tau : {1.0f, 0.3f}) {
    for (const float f_new : {-0.7f, -0.1f}) {
      const double analytic = std::exp(static_cast<double>(f_new) / tau);  // f_cur = 0
      ASSERT_NEAR(MetropolisHastingsSelector::AcceptanceProbability(0.0f, f_new, tau), analytic,
                  1e-12);
      int accepted = 0;
      for (int i = 0; i < trials; ++i) {
        const ChainResult r = MetropolisHastingsSelector::RunChain(0.0f, &f_new, 1, tau, rng);
        accepted += r.accepted;
        ASSERT_EQ(r.state, r.accepted == 1 ? 0 : -1);
      }
      const double empirical = static_cast<double>(accepted) / trials;
      EXPECT_NEAR(empirical, analytic, 0.02 * analytic) << "tau " << tau << " f' " << f_new;
    }
  }
  // A better proposal is always accepted.
  const float better = 0.5f;
  EXPECT_EQ(MetropolisHastingsSelector::RunChain(0.0f, &better, 1, 0.1f, rng).accepted, 1);
}

TEST(MetropolisHastingsSelectorTest, ChainMovesFromItsCurrentState) {
  // After accepting a' (score 1), a worse a'' (score 0) is judged against 1, not the start.
  nn::Rng rng(7);
  const float scores[2] = {1.0f, 0.0f};
  const int trials = 100000;
  int ended_on_first = 0;
  for (int i = 0; i < trials; ++i) {
    if (MetropolisHastingsSelector::RunChain(-5.0f, scores, 2, 1.0f, rng).state == 0) {
      ++ended_on_first;
    }
  }
  EXPECT_NEAR(static_cast<double>(ended_on_first) / trials, 1.0 - std::exp(-1.0), 0.01);
}

TEST(MetropolisHastingsSelectorTest, TemperatureAnnealsTowardTauEnd) {
  SelectorConfig config;
  MetropolisHastingsSelector selector(config);
  EXPECT_FLOAT_EQ(selector.Temperature(0), config.tau_start);
  EXPECT_LT(selector.Temperature(1000), selector.Temperature(10));
  EXPECT_NEAR(selector.Temperature(100000), config.tau_end, 1e-6f);
  config.proposals = 0;
  EXPECT_THROW(MetropolisHastingsSelector{config}, std::invalid_argument);
}

}  // namespace
}  // namespace bdrl::uncertainty
