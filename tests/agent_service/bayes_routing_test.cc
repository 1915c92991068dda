// Bayesian action routing: the critic check keeps a Bayesian action only where the critic rates
// it at least as high as the policy's, and the router hands the selector the clipped proposal
// and the previous executed actions, and executes and records what it chose.
#include "agent_service/bayes_routing.h"

#include <gtest/gtest.h>

#include <vector>

namespace bdrl::agent {
namespace {

// Q(s, a) = s_0 * (a_0 + a_1): a hand-built critic over 2-D inputs and actions. Keeps the rows
// it was asked about.
struct LinearCritic : QFunction {
  void QValues(const float* inputs, const float* actions, int n, float* q) override {
    calls.push_back(n);
    seen_inputs.assign(inputs, inputs + 2 * n);
    seen_actions.assign(actions, actions + 2 * n);
    for (int i = 0; i < n; ++i) q[i] = inputs[2 * i] * (actions[2 * i] + actions[2 * i + 1]);
  }
  std::vector<int> calls;
  std::vector<float> seen_inputs, seen_actions;
};

rl::Selection MakeSelection(std::vector<float> action, std::vector<int8_t> source) {
  rl::Selection s;
  const size_t n = source.size();
  s.action = std::move(action);
  s.source = std::move(source);
  s.u_model.assign(n, 0.0f);
  s.u_aleatoric.assign(n, 0.0f);
  s.u_reward.assign(n, 0.0f);
  return s;
}

TEST(GateByCriticTest, KeepsTheBayesianActionOnlyWhereTheCriticRatesItAtLeastAsHigh) {
  // s_0 = 1 everywhere: Q = a_0 + a_1.
  const std::vector<float> inputs = {1, 0, 1, 0, 1, 0, 1, 0};
  const std::vector<float> a_pi = {0.125f, 0.125f, 0.5f, 0.5f, 0.75f, 0.75f, 0.25f, 0.25f};
  // env 0: Q(a_hat) 1 > 0.25 keeps; env 1: 0.5 < 1 overruled; env 2: policy-sourced, left
  // alone though its a_hat rates lower; env 3: a tie (0.5 = 0.5) keeps.
  rl::Selection sel =
      MakeSelection({0.5f, 0.5f, 0.25f, 0.25f, -1.0f, -1.0f, 0.5f, 0.0f},
                    {rl::kSourceBayes, rl::kSourceBayes, rl::kSourcePolicy, rl::kSourceBayes});
  LinearCritic critic;
  GateWorkspace work;
  EXPECT_EQ(GateByCritic(inputs.data(), a_pi.data(), 4, 2, 2, critic, &sel, &work), 1);
  EXPECT_EQ(sel.source, (std::vector<int8_t>{rl::kSourceBayes, rl::kSourcePolicy, rl::kSourcePolicy,
                                             rl::kSourceBayes}));
  EXPECT_EQ(sel.action, (std::vector<float>{0.5f, 0.5f, 0.5f, 0.5f, -1.0f, -1.0f, 0.5f, 0.0f}));
  // One pass over 2n rows: [s, a_pi] first, then [s, a_hat].
  ASSERT_EQ(critic.calls, std::vector<int>{8});
  EXPECT_EQ(std::vector<float>(critic.seen_actions.begin(), critic.seen_actions.begin() + 8), a_pi);
  EXPECT_EQ(critic.seen_actions[8], 0.5f);
  EXPECT_EQ(std::vector<float>(critic.seen_inputs.begin() + 8, critic.seen_inputs.end()), inputs);
}

TEST(GateByCriticTest, ComparesPerStateValues) {
  // s_0 = -1 flips the preference: the larger action sum is now the worse one.
  const std::vector<float> inputs = {-1, 0};
  const std::vector<float> a_pi = {0.0f, 0.0f};
  rl::Selection sel = MakeSelection({0.5f, 0.5f}, {rl::kSourceBayes});
  LinearCritic critic;
  GateWorkspace work;
  EXPECT_EQ(GateByCritic(inputs.data(), a_pi.data(), 1, 2, 2, critic, &sel, &work), 1);
  EXPECT_EQ(sel.source[0], rl::kSourcePolicy);
  EXPECT_EQ(sel.action, a_pi);
}

TEST(CriticGateTest, ParsesOffEvalAll) {
  const CriticGate off = CriticGate::Parse("off"), eval = CriticGate::Parse("eval"),
                   all = CriticGate::Parse("all");
  EXPECT_FALSE(off.Applies(false));
  EXPECT_FALSE(off.Applies(true));
  EXPECT_FALSE(eval.Applies(false));
  EXPECT_TRUE(eval.Applies(true));
  EXPECT_TRUE(all.Applies(false));
  EXPECT_TRUE(all.Applies(true));
}

// Picks the Bayesian action (0.5, -0.5) for env 0 only; keeps what it was handed.
struct HalfSelector : rl::ActionSelector {
  bool Select(const float* inputs, const float* prev, const float* policy, int n, int in, int ad,
              bool, int64_t episode, rl::Selection* out) override {
    seen_inputs.assign(inputs, inputs + n * in);
    seen_prev.assign(prev, prev + n * ad);
    seen_policy.assign(policy, policy + n * ad);
    seen_episode = episode;
    out->action.assign(policy, policy + n * ad);
    out->source.assign(static_cast<size_t>(n), rl::kSourcePolicy);
    if (bayes) {
      out->source[0] = rl::kSourceBayes;
      out->action[0] = 0.5f;
      out->action[1] = -0.5f;
    }
    out->u_model.assign(static_cast<size_t>(n), 1.0f);
    out->u_aleatoric.assign(static_cast<size_t>(n), 2.0f);
    out->u_reward.assign(static_cast<size_t>(n), 3.0f);
    out->u_model[1] = 4.0f;
    return true;
  }
  int64_t degraded_steps() const override { return 7; }
  bool bayes = true;
  std::vector<float> seen_inputs, seen_prev, seen_policy;
  int64_t seen_episode = -1;
};

TEST(BayesRouterTest, ExecutesTheSelectionAndFeedsBackThePreviousActions) {
  BayesRouter router(CriticGate::Parse("off"), 2, 2);
  EXPECT_FALSE(router.active());
  HalfSelector selector;
  router.set_selector(&selector);
  EXPECT_TRUE(router.active());
  EXPECT_EQ(router.degraded_steps(), 7);
  router.BeginEpisodes(2);
  const std::vector<float> inputs = {1, 2, 3, 4};
  std::vector<float> actions = {2.0f, -3.0f, 0.25f, 0.75f};
  EXPECT_TRUE(router.Route(inputs.data(), 2, false, 42, nullptr, &actions));
  EXPECT_EQ(selector.seen_policy, (std::vector<float>{1.0f, -1.0f, 0.25f, 0.75f}));  // clipped
  EXPECT_EQ(selector.seen_prev, std::vector<float>(4, 0.0f));
  EXPECT_EQ(selector.seen_inputs, inputs);
  EXPECT_EQ(selector.seen_episode, 42);
  // The selection's actions replace all rows (env 1 keeps the clipped proposal).
  EXPECT_EQ(actions, (std::vector<float>{0.5f, -0.5f, 0.25f, 0.75f}));
  const float* u = router.step_uncertainty();
  EXPECT_EQ(std::vector<float>(u, u + 6), (std::vector<float>{1, 2, 3, 4, 2, 3}));
  // Without a Bayesian choice the policy's actions stay as they were, unclipped.
  selector.bayes = false;
  actions = {2.0f, 0.0f, 0.0f, 0.0f};
  EXPECT_FALSE(router.Route(inputs.data(), 2, false, 42, nullptr, &actions));
  EXPECT_EQ(selector.seen_prev, (std::vector<float>{0.5f, -0.5f, 0.25f, 0.75f}));
  EXPECT_EQ(actions, (std::vector<float>{2.0f, 0.0f, 0.0f, 0.0f}));
  // A new episode batch starts from zero previous actions again.
  router.BeginEpisodes(2);
  EXPECT_FALSE(router.Route(inputs.data(), 2, false, 43, nullptr, &actions));
  EXPECT_EQ(selector.seen_prev, std::vector<float>(4, 0.0f));
}

TEST(BayesRouterTest, TheCriticChecksOnlyWhereTheGateApplies) {
  // Q = s_0 (a_0 + a_1) with s_0 = 1: a_hat (0.5, -0.5) rates 0 against a_pi (0.5, 0.5) at 1.
  const std::vector<float> inputs = {1, 0, 1, 0};
  LinearCritic critic;
  HalfSelector selector;
  BayesRouter router(CriticGate::Parse("eval"), 2, 2);
  router.set_selector(&selector);
  router.BeginEpisodes(2);
  std::vector<float> actions = {0.5f, 0.5f, 0.0f, 0.0f};
  EXPECT_TRUE(router.Route(inputs.data(), 2, false, 0, &critic, &actions));  // training: no gate
  EXPECT_TRUE(critic.calls.empty());
  EXPECT_EQ(router.selection().source[0], rl::kSourceBayes);
  actions = {0.5f, 0.5f, 0.0f, 0.0f};
  EXPECT_FALSE(router.Route(inputs.data(), 2, true, 0, &critic, &actions));  // evaluation: gated
  EXPECT_EQ(critic.calls, std::vector<int>{4});
  EXPECT_EQ(router.selection().source[0], rl::kSourcePolicy);
  EXPECT_EQ(actions, (std::vector<float>{0.5f, 0.5f, 0.0f, 0.0f}));
  EXPECT_EQ(router.gated_steps(), 1);
  // No critic (PPO): nothing to check against.
  actions = {0.5f, 0.5f, 0.0f, 0.0f};
  EXPECT_TRUE(router.Route(inputs.data(), 2, true, 0, nullptr, &actions));
  EXPECT_EQ(router.gated_steps(), 1);
}

}  // namespace
}  // namespace bdrl::agent
