// SAC + HER on FetchReach (2 in-process envs) with the Bayesian mechanism in the same process
// (InProcessBayesSelector over UncertaintyServer): the selector must not spoil behaviour. After
// the budget the deterministic evaluation through the selector succeeds at least 80 %.
// BDRL_REACH_EPISODES, BDRL_REACH_SEED, BDRL_REACH_BAYES=0/1 and BDRL_REACH_VERBOSE=1 turn the
// test into the experiment harness of docs/method.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "agent_service/algorithms/sac.h"
#include "agent_service/env_adapters.h"
#include "agent_service/trainer.h"
#include "common/clock.h"
#include "uncertainty_service/in_process_selector.h"

namespace bdrl::uncertainty {
namespace {

int EnvInt(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::atoi(v) : fallback;
}

class Progress : public agent::TrainerObserver {
 public:
  explicit Progress(bool verbose) : verbose_(verbose) {}
  InProcessBayesSelector* selector = nullptr;
  void OnEpisode(const episode_summary_t& s, const episode_data_t*) override {
    if (s.evaluation) return;
    ++episodes_;
    successes_ += s.success ? 1 : 0;
    if (!verbose_ || episodes_ % 10 != 0) return;
    std::printf("ep %4d  success(last 10) %.1f", episodes_, successes_ / 10.0);
    successes_ = 0;
    if (selector != nullptr) {
      SelectorDiagnostics& d = selector->diagnostics();
      const double a = static_cast<double>(std::max<int64_t>(d.active_steps, 1));
      std::printf(
          "  active %3lld%% bayes %3.0f%% accept %.2f  f_pi %7.2f f_hat %7.2f gap %+6.2f  "
          "U_m %.4f U_a %.4f  |a-a_pi| %.3f |a_hat-a_pi| %.3f  g_hat %+.3f (>0 %.2f) "
          "g_best %+.3f (>0 %.2f)",
          static_cast<long long>(100 * d.active_steps / std::max<int64_t>(d.steps, 1)),
          100.0 * static_cast<double>(d.bayes_steps) / a,
          static_cast<double>(d.accepted) / static_cast<double>(std::max<int64_t>(d.proposals, 1)),
          d.policy_score / a, d.mean_score / a, d.best_proposal_gap / a, d.u_model / a,
          d.u_aleatoric / a, d.policy_distance / a, d.mean_distance / a, d.mean_advantage / a,
          static_cast<double>(d.positive_mean_advantage) / a, d.best_advantage / a,
          static_cast<double>(d.positive_best_advantage) / a);
      d.Reset();
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  void OnTrainStats(const training_stats_t&) override {}
  void OnEvaluation(const evaluation_result_t&) override {}

 private:
  bool verbose_;
  int episodes_ = 0, successes_ = 0;
};

struct ReachResult {
  double eval_success = 0.0;     // through the selector (if on)
  double policy_success = 0.0;   // the same policy without the selector
  double last100_success = 0.0;  // training episodes
  double eval_bayes_fraction = 0.0;
};

ReachResult RunReach(int episodes, int seed, bool bayes, bool verbose) {
  agent::FetchVectorEnv env(sim::TaskId::kReach, 2);
  const agent::VectorEnvSpec& spec = env.spec();
  const int input_dim = spec.obs_dim + spec.goal_dim;
  agent::TrainerConfig tc;  // configs/sac_her_reach.yaml
  tc.run_id = "reach";
  tc.algorithm = "sac";
  tc.bayes = bayes;
  tc.seed = seed;
  tc.episodes = episodes;
  tc.updates_per_step = 0.5;
  tc.learning_starts = 2;
  agent::SacConfig sc;
  sc.gamma = 0.98f;
  sc.tau = 0.05f;
  auto sac =
      std::make_unique<agent::Sac>(input_dim, spec.action_dim, sc, static_cast<uint64_t>(seed));
  Progress progress(verbose);
  std::unique_ptr<InProcessBayesSelector> selector;
  if (bayes) {
    UncertaintyServerConfig uc;
    uc.network.state_dim = input_dim;
    uc.network.action_dim = spec.action_dim;
    uc.goal_dim = spec.goal_dim;
    uc.run_id = tc.run_id;
    uc.seed = static_cast<uint64_t>(seed);
    if (const char* v = std::getenv("BDRL_REACH_TAU0")) uc.selector.tau_start = std::stof(v);
    if (const char* v = std::getenv("BDRL_REACH_TAU1")) uc.selector.tau_end = std::stof(v);
    if (const char* v = std::getenv("BDRL_REACH_MARGIN")) {
      uc.selector.advantage_margin = std::stof(v);
    }
    if (const char* v = std::getenv("BDRL_REACH_ADV")) uc.selector.advantage_score = *v == '1';
    selector = std::make_unique<InProcessBayesSelector>(uc, 50, &progress);
    progress.selector = selector.get();
  }
  agent::Trainer trainer(
      tc, env, std::move(sac), nullptr,
      selector ? static_cast<agent::TrainerObserver*>(selector.get()) : &progress);
  if (selector) trainer.set_action_selector(selector.get());
  const double start = MonotonicSeconds();
  trainer.Train();
  ReachResult r;
  const auto& s = trainer.successes();
  const size_t from = s.size() > 100 ? s.size() - 100 : 0;
  for (size_t i = from; i < s.size(); ++i) r.last100_success += s[i];
  r.last100_success /= static_cast<double>(s.size() - from);
  if (selector) selector->diagnostics().Reset();
  r.eval_success = trainer.Evaluate(20).success_rate;
  if (selector) {
    const SelectorDiagnostics& d = selector->diagnostics();
    r.eval_bayes_fraction = static_cast<double>(d.eval_bayes_steps) /
                            static_cast<double>(std::max<int64_t>(d.eval_steps, 1));
  }
  trainer.set_action_selector(nullptr);
  r.policy_success = trainer.Evaluate(20).success_rate;
  std::printf(
      "RESULT seed %d bayes %d episodes %d: eval %.2f (bayes steps %.2f), policy-only eval "
      "%.2f, last-100 training %.2f, %.0f s\n",
      seed, bayes ? 1 : 0, episodes, r.eval_success, r.eval_bayes_fraction, r.policy_success,
      r.last100_success, MonotonicSeconds() - start);
  std::fflush(stdout);
  return r;
}

TEST(BayesReachTest, SelectorKeepsSacHerReachSuccessful) {
  const int episodes = EnvInt("BDRL_REACH_EPISODES", 100);
  const int seed = EnvInt("BDRL_REACH_SEED", 1);
  const bool bayes = EnvInt("BDRL_REACH_BAYES", 1) != 0;
  const ReachResult r = RunReach(episodes, seed, bayes, EnvInt("BDRL_REACH_VERBOSE", 0) != 0);
  EXPECT_GE(r.eval_success, 0.8) << "deterministic evaluation through the selector";
}

}  // namespace
}  // namespace bdrl::uncertainty
