#include "agent_service/bayes_routing.h"

#include <algorithm>

namespace bdrl::agent {

CriticGate CriticGate::Parse(const std::string& critic_gate) {
  CriticGate g;
  g.train = critic_gate == "all";
  g.eval = g.train || critic_gate == "eval";
  return g;
}

int GateByCritic(const float* inputs, const float* policy_action, int n, int input_dim,
                 int action_dim, QFunction& critic, rl::Selection* selection, GateWorkspace* work) {
  const int ad = action_dim, in = input_dim;
  const size_t rows = static_cast<size_t>(2 * n);
  work->inputs.resize(rows * static_cast<size_t>(in));
  work->actions.resize(rows * static_cast<size_t>(ad));
  work->q.resize(rows);
  const size_t half_in = static_cast<size_t>(n * in), half_a = static_cast<size_t>(n * ad);
  std::copy_n(inputs, half_in, work->inputs.begin());
  std::copy_n(inputs, half_in, work->inputs.begin() + static_cast<long>(half_in));
  std::copy_n(policy_action, half_a, work->actions.begin());
  std::copy_n(selection->action.begin(), half_a, work->actions.begin() + static_cast<long>(half_a));
  critic.QValues(work->inputs.data(), work->actions.data(), 2 * n, work->q.data());
  int overruled = 0;
  for (int i = 0; i < n; ++i) {
    const size_t e = static_cast<size_t>(i);
    if (selection->source[e] != rl::kSourceBayes ||
        work->q[e + static_cast<size_t>(n)] >= work->q[e]) {
      continue;
    }
    selection->source[e] = rl::kSourcePolicy;
    std::copy_n(policy_action + i * ad, ad, selection->action.begin() + static_cast<long>(i * ad));
    ++overruled;
  }
  return overruled;
}

BayesRouter::BayesRouter(CriticGate gate, int input_dim, int action_dim)
    : gate_(gate), input_dim_(input_dim), action_dim_(action_dim) {}

void BayesRouter::BeginEpisodes(int n) {
  prev_action_.assign(static_cast<size_t>(n * action_dim_), 0.0f);
}

void BayesRouter::SetExecuted(const std::vector<float>& actions) {
  for (size_t j = 0; j < actions.size() && j < prev_action_.size(); ++j) {
    prev_action_[j] = std::clamp(actions[j], -1.0f, 1.0f);
  }
}

bool BayesRouter::Route(const float* inputs, int n, bool evaluation, int64_t episode,
                        QFunction* critic, std::vector<float>* actions) {
  proposal_.resize(actions->size());
  for (size_t j = 0; j < proposal_.size(); ++j) {
    proposal_[j] = std::clamp((*actions)[j], -1.0f, 1.0f);
  }
  selector_->Select(inputs, prev_action_.data(), proposal_.data(), n, input_dim_, action_dim_,
                    evaluation, episode, &selection_);
  if (critic != nullptr && gate_.Applies(evaluation)) {
    gated_steps_ += GateByCritic(inputs, proposal_.data(), n, input_dim_, action_dim_, *critic,
                                 &selection_, &gate_work_);
  }
  const bool any_bayes = std::any_of(selection_.source.begin(), selection_.source.begin() + n,
                                     [](int8_t s) { return s == rl::kSourceBayes; });
  if (any_bayes) *actions = selection_.action;
  for (size_t j = 0; j < actions->size(); ++j) {
    prev_action_[j] = std::clamp((*actions)[j], -1.0f, 1.0f);
  }
  step_uncertainty_.resize(static_cast<size_t>(3 * n));
  for (size_t i = 0; i < static_cast<size_t>(n); ++i) {
    step_uncertainty_[3 * i] = selection_.u_model[i];
    step_uncertainty_[3 * i + 1] = selection_.u_aleatoric[i];
    step_uncertainty_[3 * i + 2] = selection_.u_reward[i];
  }
  return any_bayes;
}

}  // namespace bdrl::agent
