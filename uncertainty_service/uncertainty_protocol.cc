#include "uncertainty_service/uncertainty_protocol.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace bdrl::uncertainty {
namespace {

void AssignRows(const float* data, int n, int dim, std::vector<std::vector<float>>* rows) {
  rows->resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i)
    (*rows)[static_cast<size_t>(i)].assign(data + i * dim, data + (i + 1) * dim);
}

}  // namespace

void FillUncertaintyRequest(const float* inputs, const float* prev_action,
                            const float* policy_action, int n, int input_dim, int action_dim,
                            bool evaluation, int64_t episode, uncertainty_request_t* request) {
  request->evaluation = evaluation;
  request->episode = episode;
  request->num_envs = n;
  request->state_dim = input_dim;
  request->action_dim = action_dim;
  AssignRows(inputs, n, input_dim, &request->state);
  AssignRows(prev_action, n, action_dim, &request->prev_action);
  AssignRows(policy_action, n, action_dim, &request->policy_action);
}

bool ApplyUncertaintyReply(const uncertainty_reply_t* reply, const float* policy_action, int n,
                           int action_dim, rl::Selection* out) {
  const size_t un = static_cast<size_t>(n);
  out->action.assign(policy_action, policy_action + n * action_dim);
  out->source.assign(un, rl::kSourcePolicy);
  out->u_model.assign(un, 0.0f);
  out->u_aleatoric.assign(un, 0.0f);
  out->u_reward.assign(un, 0.0f);
  out->mean_action.assign(policy_action, policy_action + n * action_dim);
  out->mean_advantage.assign(un, 0.0f);
  const bool usable = reply != nullptr && reply->num_envs == n && reply->action_dim == action_dim &&
                      (reply->status == uncertainty_reply_t::STATUS_OK ||
                       reply->status == uncertainty_reply_t::STATUS_WARMING_UP);
  if (!usable) return false;
  // A decoded reply always holds them (num_envs rows); one built in process may leave them
  // empty, and then a_hat stays the policy's action and g(a_hat) 0.
  const bool has_diagnostics =
      reply->mean_action.size() == un && reply->mean_advantage.size() == un;
  for (size_t i = 0; i < un; ++i) {
    for (int k = 0; k < action_dim; ++k) {
      const float a = reply->action[i][static_cast<size_t>(k)];
      if (std::isfinite(a))
        out->action[i * static_cast<size_t>(action_dim) + static_cast<size_t>(k)] =
            std::clamp(a, -1.0f, 1.0f);
    }
    if (has_diagnostics) {
      for (int k = 0; k < action_dim; ++k) {
        const float a = reply->mean_action[i][static_cast<size_t>(k)];
        if (std::isfinite(a))
          out->mean_action[i * static_cast<size_t>(action_dim) + static_cast<size_t>(k)] = a;
      }
      if (std::isfinite(reply->mean_advantage[i]))
        out->mean_advantage[i] = reply->mean_advantage[i];
    }
    out->source[i] = reply->source[i];
    out->u_model[i] = reply->u_model[i];
    out->u_aleatoric[i] = reply->u_aleatoric[i];
    out->u_reward[i] = reply->u_reward[i];
  }
  return true;
}

}  // namespace bdrl::uncertainty
