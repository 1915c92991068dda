#include "uncertainty_service/in_process_selector.h"

#include "agent_service/uncertainty_messages.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace bdrl::uncertainty {
namespace {

double Distance(const float* a, const float* b, int k) {
  double s = 0.0;
  for (int d = 0; d < k; ++d) s += (double{a[d]} - b[d]) * (double{a[d]} - b[d]);
  return std::sqrt(s);
}

}  // namespace

InProcessBayesSelector::InProcessBayesSelector(const UncertaintyServerConfig& config,
                                               int updates_per_episode,
                                               agent::TrainerObserver* forward)
    : server_(config), updates_per_episode_(updates_per_episode), forward_(forward) {
  request_.run_id = config.run_id;
}

bool InProcessBayesSelector::Select(const float* inputs, const float* prev_action,
                                    const float* policy_action, int n, int input_dim,
                                    int action_dim, bool evaluation, int64_t episode,
                                    agent::Selection* out) {
  request_.seq = ++seq_;
  agent::FillUncertaintyRequest(inputs, prev_action, policy_action, n, input_dim, action_dim,
                                evaluation, episode, &request_);
  const uncertainty_reply_t* reply = nullptr;
  server_.HandleRequest(request_, &reply);
  const auto un = static_cast<size_t>(n), uk = static_cast<size_t>(action_dim);
  if (!agent::ApplyUncertaintyReply(reply, policy_action, n, action_dim, out)) {
    ++degraded_;
    return false;
  }
  const bool active = reply->status == uncertainty_reply_t::STATUS_OK;
  const UncertaintyEstimator& est = server_.estimator();
  for (size_t i = 0; i < un; ++i) {
    ++diag_.steps;
    if (!active) continue;
    if (evaluation) {
      ++diag_.eval_steps;
      diag_.eval_bayes_steps += reply->source[i] == uncertainty_reply_t::SOURCE_BAYES ? 1 : 0;
      continue;
    }
    const int e = static_cast<int>(i);
    const EnvEstimate& s = est.estimate(e);
    ++diag_.active_steps;
    diag_.bayes_steps += reply->source[i] == uncertainty_reply_t::SOURCE_BAYES ? 1 : 0;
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

}  // namespace bdrl::uncertainty
