// ActionSelector: the hook through which the Bayesian mechanism (bdrl-uncertainty) chooses the
// executed action from the policy's proposal. Without a selector the trainer executes the
// policy's action and draws nothing extra, so --bayes off is bit-identical to the plain
// algorithm. No LCM here; the LCM client implements it in
// uncertainty_service/uncertainty_client.h.
#pragma once

#include <cstdint>
#include <vector>

namespace bdrl::rl {

inline constexpr int8_t kSourcePolicy = 0;  // uncertainty_reply_t::SOURCE_POLICY
inline constexpr int8_t kSourceBayes = 1;   // uncertainty_reply_t::SOURCE_BAYES

struct Selection {
  std::vector<float> action;                          // n x action_dim, executed
  std::vector<int8_t> source;                         // n, kSourcePolicy or kSourceBayes
  std::vector<float> u_model, u_aleatoric, u_reward;  // n each (Eq. 8, 9, 11)
  // Diagnostics: the network's mean action a_hat (n x action_dim; the policy's action when the
  // service did not answer) and the return head's advantage g(a_hat) over a_pi (n).
  std::vector<float> mean_action, mean_advantage;
};

class ActionSelector {
 public:
  virtual ~ActionSelector() = default;
  // inputs: n x input_dim normalised [o, g]; prev_action and policy_action: n x action_dim.
  // Fills `out` for n envs. Returns false when it fell back to the policy's actions (degraded).
  virtual bool Select(const float* inputs, const float* prev_action, const float* policy_action,
                      int n, int input_dim, int action_dim, bool evaluation, int64_t episode,
                      Selection* out) = 0;
  virtual int64_t degraded_steps() const = 0;
};

}  // namespace bdrl::rl
