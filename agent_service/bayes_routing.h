// Bayesian action routing: the ActionSelector (bdrl-uncertainty) chooses each env's executed
// action from the policy's proposal, and the critic check (critic_gate) may overrule its
// choice. Given the policy's actions, the selector and the critic, BayesRouter yields the
// executed actions with each step's source and uncertainties. No LCM here.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "agent_service/algorithms/algorithm.h"
#include "rl/action_selector.h"

namespace bdrl::agent {

// Where the critic check applies: critic_gate "off" (never), "eval" (evaluation episodes) or
// "all" (training too).
struct CriticGate {
  bool train = false, eval = false;
  static CriticGate Parse(const std::string& critic_gate);
  bool Applies(bool evaluation) const { return evaluation ? eval : train; }
};

// The critic check: where selection picks the Bayesian network's action a_hat, it stays only if
// Q(s, a_hat) >= Q(s, a_pi); else the policy's a_pi (policy_action) and kSourcePolicy replace
// it. inputs: n x input_dim; policy_action: n x action_dim. One critic pass over 2n rows, [s_i,
// a_pi_i] then [s_i, a_hat_i], through the workspaces. Returns the choices overruled.
struct GateWorkspace {
  std::vector<float> inputs, actions, q;
};
int GateByCritic(const float* inputs, const float* policy_action, int n, int input_dim,
                 int action_dim, QFunction& critic, rl::Selection* selection, GateWorkspace* work);

class BayesRouter {
 public:
  BayesRouter(CriticGate gate, int input_dim, int action_dim);

  // The selector every Route asks; null: routing off.
  void set_selector(rl::ActionSelector* selector) { selector_ = selector; }
  bool active() const { return selector_ != nullptr; }
  // A new lockstep episode of n envs: the previous actions a_{t-1} start at zero.
  void BeginEpisodes(int n);
  // actions: the policy's n x action_dim proposal in, the executed actions out. The selector
  // sees the proposal clipped to [-1, 1] and the previous executed actions; critic (null: none)
  // checks its Bayesian choices where the gate applies. Where any env executes a Bayesian
  // action, actions becomes the selection's actions. Returns whether it did.
  bool Route(const float* inputs, int n, bool evaluation, int64_t episode, QFunction* critic,
             std::vector<float>* actions);
  // The actions executed after Route when the caller changed them (kept exploration): the
  // next request's previous actions a_{t-1}.
  void SetExecuted(const std::vector<float>& actions);
  // The last Route's per-env sources and uncertainties.
  const rl::Selection& selection() const { return selection_; }
  // The last Route's n rows of [U_model, U_aleatoric, U_reward] (VectorEnv::SetStepUncertainty).
  const float* step_uncertainty() const { return step_uncertainty_.data(); }
  // Bayesian choices the critic check replaced by the policy's action.
  int64_t gated_steps() const { return gated_steps_; }
  int64_t degraded_steps() const { return selector_ ? selector_->degraded_steps() : 0; }

 private:
  CriticGate gate_;
  int input_dim_, action_dim_;
  rl::ActionSelector* selector_ = nullptr;
  rl::Selection selection_;
  std::vector<float> proposal_, prev_action_, step_uncertainty_;  // scratch: Route runs per step
  GateWorkspace gate_work_;
  int64_t gated_steps_ = 0;
};

}  // namespace bdrl::agent
