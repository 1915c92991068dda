// The whole Bayesian loop over LCM in a private network namespace: bdrl-sim, bdrl-uncertainty
// and bdrl-agent --bayes on as real processes, SAC + HER on FetchReach. Every published
// uncertainty is finite and non-negative, with the selector (bayes_mechanism: selector) the
// Bayesian network's actions are executed after warm-up, the service trains on the agent's
// episodes, and U_model falls as it trains: along the episodes the agent publishes and on the
// service's fixed reference states (BAYES_TRAIN). With the default mechanism (SAC: the bonus)
// two runs with one seed publish identical episodes. Both cases run bdrl-uncertainty --lockstep.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "bdrl/episode_summary_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "common/clock.h"
#include "common/lcm_bus.h"
#include "support/child_process.h"
#include "support/handle_until.h"

namespace bdrl {
namespace {

TEST(BayesNetnsTest, UncertaintiesAreFiniteAndTheServiceTrains) {
  BDRL_SKIP_WITHOUT_NETNS();
  const std::string runs = ::testing::TempDir() + "/bayes_netns_runs";
  LcmBus bus;
  std::vector<episode_summary_t> episodes;
  training_stats_t bayes_stats{}, agent_stats{};
  std::vector<training_stats_t> bayes_series;
  bus.Subscribe<episode_summary_t>("AGENT_EPISODE",
                                   [&](const std::string&, const episode_summary_t& s) {
                                     if (!s.evaluation) episodes.push_back(s);
                                   });
  bus.Subscribe<training_stats_t>("BAYES_TRAIN",
                                  [&](const std::string&, const training_stats_t& s) {
                                    bayes_stats = s;
                                    bayes_series.push_back(s);
                                  });
  bus.Subscribe<training_stats_t>(
      "AGENT_TRAIN", [&](const std::string&, const training_stats_t& s) { agent_stats = s; });
  testing::ChildProcess sim(
      {BDRL_BINARY_DIR "/sim_service/bdrl-sim", "--task", "FetchReach", "--envs", "2"});
  // Lockstep: every reply, and so every number asserted below, is a function of the seed, not
  // of how fast the service trains beside the agent.
  testing::ChildProcess bayes({BDRL_BINARY_DIR "/uncertainty_service/bdrl-uncertainty", "--task",
                               "FetchReach", "--lockstep"});
  testing::ChildProcess agent({BDRL_BINARY_DIR "/agent_service/bdrl-agent", "--config",
                               BDRL_SOURCE_DIR "/configs/sac_her_reach.yaml", "--bayes", "on",
                               "--episodes", "120", "--set", "runs_dir=" + runs, "--set",
                               "eval_episodes=10", "--set", "bayes_lockstep=true", "--set",
                               "bayes_mechanism=selector"});
  const double deadline = MonotonicSeconds() + 900.0;
  while (agent.running() && MonotonicSeconds() < deadline) bus.Handle(50);
  const int status = agent.Stop();
  testing::HandleQueued(bus);  // the last summaries
  ASSERT_TRUE(WIFEXITED(status)) << "agent did not finish";
  EXPECT_EQ(WEXITSTATUS(status), 0);
  ASSERT_EQ(episodes.size(), 120u);
  double bayes_fraction = 0.0;
  for (const auto& e : episodes) {
    for (double u : {e.mean_u_model, e.mean_u_aleatoric, e.mean_u_reward}) {
      EXPECT_TRUE(std::isfinite(u)) << "episode " << e.episode;
      EXPECT_GE(u, 0.0) << "episode " << e.episode;
    }
    bayes_fraction += e.bayes_action_fraction / static_cast<double>(episodes.size());
  }
  EXPECT_GT(bayes_fraction, 0.0) << "the Bayesian network's action was never executed";
  // U_model of the first 20 episodes after warm-up against the last 20.
  const auto mean_u = [&](size_t from, size_t to) {
    double sum = 0.0;
    for (size_t i = from; i < to; ++i) sum += episodes[i].mean_u_model;
    return sum / static_cast<double>(to - from);
  };
  for (size_t i = 0; i < episodes.size(); i += 10) {
    std::printf("episodes %zu-%zu: mean U_model %.4f\n", i, i + 9, mean_u(i, i + 10));
  }
  // The concrete-dropout rates fall as data accumulates (regulariser weight 2/N), and U_model
  // with them. With the lockstep service these numbers follow from the seed (5950 updates at
  // the budget of 50 per episode): episodes 10-29 0.074, 100-119 0.019; reference states 0.069
  // at episodes 6-30, 0.018 at 100-120. Asserted as a fall of at least 40 %.
  EXPECT_GT(mean_u(20, 120), 0.0);
  EXPECT_LT(mean_u(100, 120), 0.6 * mean_u(10, 30)) << "U_model did not fall along the episodes";
  const auto reference = [&](int64_t from, int64_t to) {
    double sum = 0.0;
    int n = 0;
    for (const auto& s : bayes_series) {
      if (s.episode >= from && s.episode < to) sum += s.bayes_reference_u_model, ++n;
    }
    return n > 0 ? sum / n : 0.0;
  };
  for (const auto& s : bayes_series) {
    std::printf("BAYES_TRAIN episode %3lld: reference U_model %.4f\n",
                static_cast<long long>(s.episode), s.bayes_reference_u_model);
  }
  EXPECT_GT(reference(20, 40), 0.0);
  EXPECT_TRUE(std::isfinite(reference(100, 121)));
  EXPECT_LT(reference(100, 121), 0.6 * reference(6, 31))
      << "U_model on the reference states did not fall (" << bayes_stats.updates << " updates)";
  EXPECT_GT(bayes_stats.updates, 0);
  EXPECT_EQ(agent_stats.degraded_steps, 0) << "steps without a lockstep reply";
}

// One SAC + Bayes FetchReach run (the default mechanism) of `episodes` training episodes with
// bdrl-uncertainty --lockstep; the summaries of its training and evaluation episodes, in order.
std::vector<episode_summary_t> LockstepRun(const std::string& runs, int episodes,
                                           int64_t* degraded) {
  LcmBus bus;
  std::vector<episode_summary_t> summaries;
  training_stats_t agent_stats{};
  bus.Subscribe<episode_summary_t>(
      "AGENT_EPISODE",
      [&](const std::string&, const episode_summary_t& s) { summaries.push_back(s); }, nullptr,
      400);
  bus.Subscribe<training_stats_t>(
      "AGENT_TRAIN", [&](const std::string&, const training_stats_t& s) { agent_stats = s; });
  testing::ChildProcess sim(
      {BDRL_BINARY_DIR "/sim_service/bdrl-sim", "--task", "FetchReach", "--envs", "2"});
  testing::ChildProcess bayes({BDRL_BINARY_DIR "/uncertainty_service/bdrl-uncertainty", "--task",
                               "FetchReach", "--lockstep", "--warmup-episodes", "6",
                               "--warmup-updates", "50"});
  testing::ChildProcess agent({BDRL_BINARY_DIR "/agent_service/bdrl-agent", "--config",
                               BDRL_SOURCE_DIR "/configs/sac_her_reach.yaml", "--bayes", "on",
                               "--episodes", std::to_string(episodes), "--set", "runs_dir=" + runs,
                               "--set", "eval_every=10", "--set", "eval_episodes=2", "--set",
                               "bayes_lockstep=true"});
  const double deadline = MonotonicSeconds() + 600.0;
  while (agent.running() && MonotonicSeconds() < deadline) bus.Handle(50);
  const int status = agent.Stop();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "agent did not finish cleanly";
  testing::HandleQueued(bus);  // the last summaries
  *degraded = agent_stats.degraded_steps;
  return summaries;
}

TEST(BayesNetnsTest, LockstepRunsWithOneSeedAreIdentical) {
  BDRL_SKIP_WITHOUT_NETNS();
  const std::string runs = ::testing::TempDir() + "/bayes_lockstep_runs";
  int64_t degraded_a = 0, degraded_b = 0;
  const std::vector<episode_summary_t> a = LockstepRun(runs, 40, &degraded_a);
  const std::vector<episode_summary_t> b = LockstepRun(runs, 40, &degraded_b);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GE(a.size(), 40u);
  EXPECT_EQ(degraded_a, 0);
  EXPECT_EQ(degraded_b, 0);
  // --bayes on is the default mechanism, for SAC the bonus: the policy acts, and each step's
  // U_model from the service goes into the replay as its bonus.
  double u_model_after_warmup = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].episode, b[i].episode);
    EXPECT_EQ(a[i].evaluation, b[i].evaluation);
    EXPECT_EQ(a[i].episode_return, b[i].episode_return) << "episode " << a[i].episode;
    EXPECT_EQ(a[i].mean_u_model, b[i].mean_u_model) << "episode " << a[i].episode;
    EXPECT_EQ(a[i].mean_u_aleatoric, b[i].mean_u_aleatoric) << "episode " << a[i].episode;
    EXPECT_EQ(a[i].mean_u_reward, b[i].mean_u_reward) << "episode " << a[i].episode;
    EXPECT_EQ(a[i].bayes_action_fraction, b[i].bayes_action_fraction) << "episode " << a[i].episode;
    EXPECT_EQ(a[i].bayes_action_fraction, 0.0) << "the bonus runs the policy's actions";
    if (!a[i].evaluation && a[i].episode > 6) u_model_after_warmup += a[i].mean_u_model;
  }
  // The comparison covers the service's answers at work, not only the warm-up.
  EXPECT_GT(u_model_after_warmup, 0.0) << "no uncertainty reached the agent after warm-up";
}

}  // namespace
}  // namespace bdrl
