// InProcessBayesSelector: the Bayesian mechanism in the agent's process, without LCM. It is the
// agent's ActionSelector (each step becomes an uncertainty_request_t answered by an
// UncertaintyServer) and its TrainerObserver (each finished training episode is fed to the
// server, followed by a bounded number of training updates, as the service's loop does). Used
// by in-process experiments and tests; the deployed system runs the same server behind LCM.
#pragma once

#include <cstdint>

#include "agent_service/action_selector.h"
#include "agent_service/trainer.h"
#include "uncertainty_service/uncertainty_server.h"

namespace bdrl::uncertainty {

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

class InProcessBayesSelector : public agent::ActionSelector, public agent::TrainerObserver {
 public:
  /// updates_per_episode: training updates after each episode received (the service's budget).
  /// `forward` (may be null) receives every observer call after this one.
  InProcessBayesSelector(const UncertaintyServerConfig& config, int updates_per_episode,
                         agent::TrainerObserver* forward = nullptr);

  bool Select(const float* inputs, const float* prev_action, const float* policy_action, int n,
              int input_dim, int action_dim, bool evaluation, int64_t episode,
              agent::Selection* out) override;
  int64_t degraded_steps() const override { return degraded_; }

  void OnEpisode(const episode_summary_t& summary, const episode_data_t* data) override;
  void OnTrainStats(const training_stats_t& stats) override;
  void OnEvaluation(const evaluation_result_t& result) override;

  UncertaintyServer& server() { return server_; }
  SelectorDiagnostics& diagnostics() { return diag_; }

 private:
  UncertaintyServer server_;
  int updates_per_episode_;
  agent::TrainerObserver* forward_;
  uncertainty_request_t request_;
  int64_t seq_ = 0, degraded_ = 0;
  SelectorDiagnostics diag_;
};

}  // namespace bdrl::uncertainty
