// The selector: empirical acceptance on a two-candidate case equals the analytic
// Metropolis-Hastings probability; the temperature anneals from tau_start toward tau_end.
#include "uncertainty_service/metropolis_hastings_selector.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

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

// Choose(): the whole per-step rule of the server.
CandidateScores Scores(const float* f, const float* g) {
  CandidateScores s;
  s.policy_score = -2.0f;
  s.mean_score = -1.0f;     // f(a_hat) > f(a_pi)
  s.mean_advantage = 0.5f;  // g(a_hat) below the default margin 1
  s.proposal_scores = f;
  s.proposal_advantages = g;
  s.num_proposals = 3;
  return s;
}

TEST(MetropolisHastingsSelectorTest, ChooseKeepsThePolicyWhileWarmingUpWithoutDraws) {
  const MetropolisHastingsSelector selector{SelectorConfig{}};
  const float f[3] = {5.0f, 5.0f, 5.0f}, g[3] = {5.0f, 5.0f, 5.0f};
  nn::Rng rng(3), untouched(3);
  for (const bool evaluation : {false, true}) {
    const ActionChoice c = selector.Choose(Scores(f, g), false, evaluation, 0.1f, rng);
    EXPECT_EQ(c.candidate, ActionChoice::kPolicy);
    EXPECT_FALSE(c.bayes());
    EXPECT_EQ(c.proposals, 0);
  }
  EXPECT_EQ(rng, untouched);  // the dropout and chain streams stay where they were
}

TEST(MetropolisHastingsSelectorTest, ChooseInEvaluationIsGreedyWithoutDraws) {
  const float f[3] = {5.0f, 5.0f, 5.0f}, g[3] = {5.0f, 5.0f, 5.0f};
  nn::Rng rng(4), untouched(4);
  SelectorConfig config;
  const MetropolisHastingsSelector by_g(config);
  // g(a_hat) = 0.5 is not above the margin 1: a_pi; with margin 0.25 it is: a_hat.
  EXPECT_EQ(by_g.Choose(Scores(f, g), true, true, 0.1f, rng).candidate, ActionChoice::kPolicy);
  config.advantage_margin = 0.25f;
  EXPECT_EQ(
      MetropolisHastingsSelector(config).Choose(Scores(f, g), true, true, 0.1f, rng).candidate,
      ActionChoice::kMean);
  // By f: f(a_hat) = -1 > f(a_pi) = -2.
  config.advantage_score = false;
  config.advantage_margin = 100.0f;
  const ActionChoice c =
      MetropolisHastingsSelector(config).Choose(Scores(f, g), true, true, 0.1f, rng);
  EXPECT_EQ(c.candidate, ActionChoice::kMean);
  EXPECT_TRUE(c.bayes());
  EXPECT_EQ(c.acceptance, 0.0f);
  EXPECT_EQ(rng, untouched);
}

TEST(MetropolisHastingsSelectorTest, ChooseInTrainingRunsTheChainOnTheConfiguredScore) {
  SelectorConfig config;
  config.advantage_margin = 0.5f;
  // g: proposal 1 far above the margin, the others far below; f: the reverse.
  const float f[3] = {10.0f, -10.0f, 10.0f}, g[3] = {-10.0f, 10.0f, -10.0f};
  for (const bool advantage : {true, false}) {
    config.advantage_score = advantage;
    const MetropolisHastingsSelector selector(config);
    nn::Rng rng(11), expected_rng(11);
    const ChainResult chain =
        advantage ? MetropolisHastingsSelector::RunChain(0.5f, g, 3, 0.1f, expected_rng)
                  : MetropolisHastingsSelector::RunChain(-2.0f, f, 3, 0.1f, expected_rng);
    const ActionChoice c = selector.Choose(Scores(f, g), true, false, 0.1f, rng);
    EXPECT_EQ(c.candidate, advantage ? 1 : 2) << advantage;
    EXPECT_EQ(c.candidate, chain.state);
    EXPECT_EQ(c.accepted, chain.accepted);
    EXPECT_EQ(c.proposals, 3);
    EXPECT_FLOAT_EQ(c.acceptance, static_cast<float>(chain.acceptance_rate()));
    EXPECT_EQ(rng, expected_rng);  // the same draws as the chain alone
  }
}

// Thompson (greedy): proposal 0 runs when its advantage beats m, else a_pi; nothing is drawn.
TEST(MetropolisHastingsSelectorTest, GreedyChoiceTakesTheSampledActionWhenItBeatsTheMargin) {
  SelectorConfig config;
  config.greedy = true;
  config.advantage_margin = 0.5f;
  const MetropolisHastingsSelector selector(config);
  const float inf = std::numeric_limits<float>::infinity();
  float advantages[3] = {0.6f, -inf, -inf};
  const float scores[3] = {0.0f, 0.0f, 0.0f};
  CandidateScores s;
  s.proposal_advantages = advantages;
  s.proposal_scores = scores;
  s.num_proposals = 3;
  nn::Rng rng(1), untouched(1);
  EXPECT_EQ(selector.Choose(s, true, false, 0.1f, rng).candidate, 0);
  advantages[0] = 0.4f;
  EXPECT_EQ(selector.Choose(s, true, false, 0.1f, rng).candidate, ActionChoice::kPolicy);
  advantages[0] = 5.0f;
  EXPECT_EQ(selector.Choose(s, false, false, 0.1f, rng).candidate, ActionChoice::kPolicy);
  EXPECT_EQ(nn::UniformFloat(rng), nn::UniformFloat(untouched));
}

}  // namespace
}  // namespace bdrl::uncertainty
