// SAC + HER on FetchReach (2 in-process envs) with the Bayesian mechanism in the same process
// (InProcessBayesSelector below, over UncertaintyServer and the service's wire protocol): the
// selector must not spoil behaviour. After the budget the deterministic evaluation, through the
// selector and of the policy alone, succeeds at least 80 %, and the selector has executed
// Bayesian actions, but on a minority of the steps, in training and in evaluation.
// BDRL_REACH_EPISODES, BDRL_REACH_SEED, BDRL_REACH_BAYES=0/1 and BDRL_REACH_VERBOSE=1 turn the
// test into the experiment harness of docs/method.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "agent_service/algorithms/sac.h"
#include "agent_service/env_adapters.h"
#include "agent_service/trainer.h"
#include "common/clock.h"
#include "uncertainty_service/uncertainty_protocol.h"
#include "uncertainty_service/uncertainty_server.h"

namespace bdrl::uncertainty {
namespace {

// Per-step diagnostics of the selector, summed since the last Reset().
struct SelectorDiagnostics {
  int64_t steps = 0;                             // env steps answered
  int64_t active_steps = 0;                      // ... with the selector active (warm)
  int64_t bayes_steps = 0;                       // ... that executed the Bayesian network's action
  int64_t eval_steps = 0, eval_bayes_steps = 0;  // evaluation steps while warm, and a_hat chosen
  int64_t proposals = 0, accepted = 0;
  double policy_score = 0.0;       // sum of f(a_pi) over active steps
  double mean_score = 0.0;         // sum of f(a_hat)
  double best_proposal_gap = 0.0;  // sum of max_j f(a'_j) - f(a_pi)
  double mean_advantage = 0.0;     // sum of g(a_hat)
  double best_advantage = 0.0;     // sum of max_j g(a'_j)
  int64_t positive_mean_advantage = 0, positive_best_advantage = 0;  // steps with g > 0
  double u_model = 0.0, u_aleatoric = 0.0;                           // sums over active steps
  double policy_distance = 0.0;  // sum of ||a_exec - a_pi|| over active steps
  double mean_distance = 0.0;    // sum of ||a_hat - a_pi||
  void Reset() { *this = SelectorDiagnostics{}; }
};

// The Bayesian mechanism in the agent's process, without LCM: the agent's ActionSelector (each
// step becomes an uncertainty_request_t answered by an UncertaintyServer) and its
// TrainerObserver (each finished training episode is fed to the server, followed by a bounded
// number of training updates, as the service's loop does).
class InProcessBayesSelector : public rl::ActionSelector, public agent::TrainerObserver {
 public:
  /// updates_per_episode: training updates after each episode received (the service's budget).
  /// `forward` (may be null) receives every observer call after this one.
  InProcessBayesSelector(const UncertaintyServerConfig& config, int updates_per_episode,
                         agent::TrainerObserver* forward = nullptr);

  bool Select(const float* inputs, const float* prev_action, const float* policy_action, int n,
              int input_dim, int action_dim, bool evaluation, int64_t episode,
              rl::Selection* out) override;
  int64_t degraded_steps() const override { return degraded_; }

  void OnEpisode(const episode_summary_t& summary, const episode_data_t* data) override;
  void OnTrainStats(const training_stats_t& stats) override;
  void OnEvaluation(const evaluation_result_t& result) override;

  UncertaintyServer& server() { return server_; }
  SelectorDiagnostics& diagnostics() { return diag_; }
  // Over the whole run (never reset): training steps answered, those with the selector warm,
  // and those of them that executed the Bayesian network's action.
  int64_t total_train_steps() const { return total_train_; }
  int64_t total_active_steps() const { return total_active_; }
  int64_t total_bayes_steps() const { return total_bayes_; }

 private:
  UncertaintyServer server_;
  int updates_per_episode_;
  agent::TrainerObserver* forward_;
  uncertainty_request_t request_;
  int64_t seq_ = 0, degraded_ = 0;
  int64_t total_train_ = 0, total_active_ = 0, total_bayes_ = 0;
  SelectorDiagnostics diag_;
};

double Distance(const float* a, const float* b, int k) {
  double s = 0.0;
  for (int d = 0; d < k; ++d) s += (double{a[d]} - b[d]) * (double{a[d]} - b[d]);
  return std::sqrt(s);
}

InProcessBayesSelector::InProcessBayesSelector(const UncertaintyServerConfig& config,
                                               int updates_per_episode,
                                               agent::TrainerObserver* forward)
    : server_(config), updates_per_episode_(updates_per_episode), forward_(forward) {
  request_.run_id = config.run_id;
}

bool InProcessBayesSelector::Select(const float* inputs, const float* prev_action,
                                    const float* policy_action, int n, int input_dim,
                                    int action_dim, bool evaluation, int64_t episode,
                                    rl::Selection* out) {
  request_.seq = ++seq_;
  FillUncertaintyRequest(inputs, prev_action, policy_action, n, input_dim, action_dim, evaluation,
                         episode, &request_);
  const uncertainty_reply_t* reply = nullptr;
  server_.HandleRequest(request_, &reply);
  const auto un = static_cast<size_t>(n), uk = static_cast<size_t>(action_dim);
  if (!ApplyUncertaintyReply(reply, policy_action, n, action_dim, out)) {
    ++degraded_;
    return false;
  }
  const bool active = reply->status == uncertainty_reply_t::STATUS_OK;
  const UncertaintyEstimator& est = server_.estimator();
  for (size_t i = 0; i < un; ++i) {
    ++diag_.steps;
    total_train_ += evaluation ? 0 : 1;
    if (!active) continue;
    if (evaluation) {
      ++diag_.eval_steps;
      diag_.eval_bayes_steps += reply->source[i] == uncertainty_reply_t::SOURCE_BAYES ? 1 : 0;
      continue;
    }
    const int e = static_cast<int>(i);
    const EnvEstimate& s = est.estimate(e);
    ++diag_.active_steps;
    const int64_t bayes = reply->source[i] == uncertainty_reply_t::SOURCE_BAYES ? 1 : 0;
    diag_.bayes_steps += bayes;
    ++total_active_;
    total_bayes_ += bayes;
    const int j_count = est.config().proposals;
    diag_.proposals += j_count;
    diag_.accepted += std::lround(reply->acceptance_rate[i] * static_cast<float>(j_count));
    diag_.policy_score += s.policy_score;
    diag_.mean_score += s.mean_score;
    const float* ps = est.proposal_scores(e);
    diag_.best_proposal_gap += *std::max_element(ps, ps + j_count) - s.policy_score;
    const float* pg = est.proposal_advantages(e);
    const float best = *std::max_element(pg, pg + j_count);
    diag_.mean_advantage += s.mean_advantage;
    diag_.best_advantage += best;
    diag_.positive_mean_advantage += s.mean_advantage > 0.0f ? 1 : 0;
    diag_.positive_best_advantage += best > 0.0f ? 1 : 0;
    diag_.u_model += s.u_model;
    diag_.u_aleatoric += s.u_aleatoric;
    const float* pi = policy_action + i * uk;
    diag_.policy_distance += Distance(reply->action[i].data(), pi, action_dim);
    diag_.mean_distance += Distance(est.mean_action(e), pi, action_dim);
  }
  return true;
}

void InProcessBayesSelector::OnEpisode(const episode_summary_t& summary,
                                       const episode_data_t* data) {
  if (data != nullptr) {
    std::string error;
    if (server_.AddEpisode(*data, &error)) {
      for (int u = 0; u < updates_per_episode_ && server_.CanTrain(); ++u) server_.Train();
    }
  }
  if (forward_ != nullptr) forward_->OnEpisode(summary, data);
}

void InProcessBayesSelector::OnTrainStats(const training_stats_t& stats) {
  if (forward_ != nullptr) forward_->OnTrainStats(stats);
}

void InProcessBayesSelector::OnEvaluation(const evaluation_result_t& result) {
  if (forward_ != nullptr) forward_->OnEvaluation(result);
}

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
  int64_t eval_active_steps = 0;      // evaluation steps answered with the selector warm
  int64_t train_steps = 0;            // training env steps
  int64_t train_active_steps = 0;     // ... answered with the selector warm
  double train_bayes_fraction = 0.0;  // of the active ones, executing the Bayesian action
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
  if (selector) {
    r.train_steps = selector->total_train_steps();
    r.train_active_steps = selector->total_active_steps();
    r.train_bayes_fraction = static_cast<double>(selector->total_bayes_steps()) /
                             static_cast<double>(std::max<int64_t>(r.train_active_steps, 1));
    selector->diagnostics().Reset();
  }
  r.eval_success = trainer.Evaluate(20).success_rate;
  if (selector) {
    const SelectorDiagnostics& d = selector->diagnostics();
    r.eval_active_steps = d.eval_steps;
    r.eval_bayes_fraction = static_cast<double>(d.eval_bayes_steps) /
                            static_cast<double>(std::max<int64_t>(d.eval_steps, 1));
  }
  trainer.set_action_selector(nullptr);
  r.policy_success = trainer.Evaluate(20).success_rate;
  std::printf(
      "RESULT seed %d bayes %d episodes %d: eval %.2f (bayes steps %.3f of %lld active), "
      "policy-only eval %.2f, last-100 training %.2f, training bayes steps %.3f of %lld active "
      "(of %lld), %.0f s\n",
      seed, bayes ? 1 : 0, episodes, r.eval_success, r.eval_bayes_fraction,
      static_cast<long long>(r.eval_active_steps), r.policy_success, r.last100_success,
      r.train_bayes_fraction, static_cast<long long>(r.train_active_steps),
      static_cast<long long>(r.train_steps), MonotonicSeconds() - start);
  std::fflush(stdout);
  return r;
}

TEST(BayesReachTest, SelectorKeepsSacHerReachSuccessful) {
  const int episodes = EnvInt("BDRL_REACH_EPISODES", 100);
  const int seed = EnvInt("BDRL_REACH_SEED", 1);
  const bool bayes = EnvInt("BDRL_REACH_BAYES", 1) != 0;
  const ReachResult r = RunReach(episodes, seed, bayes, EnvInt("BDRL_REACH_VERBOSE", 0) != 0);
  EXPECT_GE(r.eval_success, 0.8) << "deterministic evaluation through the selector";
  EXPECT_GE(r.policy_success, 0.8) << "deterministic evaluation of the policy alone";
  if (!bayes) return;
  // The selector took part (seed 1, 100 episodes: warm on 4000 of the 5000 training steps,
  // the Bayesian action on 11.8 % of them, and on 14 of the 1000 evaluation steps), and the
  // conservative rule kept it the exception: a selector that never acts, or never warms up,
  // fails the lower bounds; one that replaces most actions (the baseline rule: 99 %) fails the
  // upper ones.
  EXPECT_GE(r.train_active_steps, r.train_steps / 2) << "the selector hardly ever warm";
  EXPECT_GE(r.train_bayes_fraction, 0.02) << "training executed (almost) no Bayesian action";
  EXPECT_LE(r.train_bayes_fraction, 0.5) << "training ran mostly Bayesian actions";
  EXPECT_EQ(r.eval_active_steps, 20 * 50) << "evaluation did not go through the warm selector";
  EXPECT_GE(r.eval_bayes_fraction, 0.005) << "evaluation never took a_hat";
  EXPECT_LE(r.eval_bayes_fraction, 0.5) << "evaluation took a_hat mostly";
}

}  // namespace
}  // namespace bdrl::uncertainty
