#include "agent_service/bayes_client.h"

#include <algorithm>
#include <cmath>

#include "common/clock.h"

namespace bdrl::agent {

BayesClient::BayesClient(LcmBus& bus, std::string run_id, int timeout_ms)
    : bus_(bus), run_id_(std::move(run_id)), timeout_ms_(timeout_ms), seq_(WallMicros()) {
  bus_.Subscribe<uncertainty_reply_t>(
      kBayesReplyChannel,
      [this](const std::string&, const uncertainty_reply_t& reply) {
        if (reply.run_id != run_id_ || reply.seq != request_.seq) return;  // late or foreign
        reply_ = reply;
        have_reply_ = true;
      },
      nullptr, 4);
}

namespace {
std::vector<std::vector<float>> Rows(const float* data, int n, int dim) {
  std::vector<std::vector<float>> rows(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i)
    rows[static_cast<size_t>(i)].assign(data + i * dim, data + (i + 1) * dim);
  return rows;
}
}  // namespace

bool BayesClient::Select(const float* inputs, const float* prev_action, const float* policy_action,
                         int n, int input_dim, int action_dim, bool evaluation, int64_t episode,
                         Selection* out) {
  request_.utime = WallMicros();
  request_.run_id = run_id_;
  request_.seq = ++seq_;
  request_.evaluation = evaluation;
  request_.episode = episode;
  request_.num_envs = n;
  request_.state_dim = input_dim;
  request_.action_dim = action_dim;
  request_.state = Rows(inputs, n, input_dim);
  request_.prev_action = Rows(prev_action, n, action_dim);
  request_.policy_action = Rows(policy_action, n, action_dim);
  have_reply_ = false;
  for (int attempt = 0; attempt < 2 && !have_reply_; ++attempt) {
    bus_.Publish(kBayesRequestChannel, request_);
    const double deadline = MonotonicSeconds() + timeout_ms_ * 1e-3 / 2;
    while (!have_reply_ && MonotonicSeconds() < deadline) bus_.Handle(1);
  }
  out->action.assign(policy_action, policy_action + n * action_dim);
  out->source.assign(static_cast<size_t>(n), kSourcePolicy);
  out->u_model.assign(static_cast<size_t>(n), 0.0f);
  out->u_aleatoric.assign(static_cast<size_t>(n), 0.0f);
  out->u_reward.assign(static_cast<size_t>(n), 0.0f);
  const bool usable = have_reply_ && reply_.num_envs == n && reply_.action_dim == action_dim &&
                      (reply_.status == uncertainty_reply_t::STATUS_OK ||
                       reply_.status == uncertainty_reply_t::STATUS_WARMING_UP);
  if (have_reply_ && !usable) ++errors_;
  last_degraded_ = !usable;
  if (!usable) {
    ++degraded_;
    return false;
  }
  for (int i = 0; i < n; ++i) {
    const size_t r = static_cast<size_t>(i);
    for (int k = 0; k < action_dim; ++k) {
      const float a = reply_.action[r][static_cast<size_t>(k)];
      if (std::isfinite(a))
        out->action[static_cast<size_t>(i * action_dim + k)] = std::clamp(a, -1.0f, 1.0f);
    }
    out->source[r] = reply_.source[r];
    out->u_model[r] = reply_.u_model[r];
    out->u_aleatoric[r] = reply_.u_aleatoric[r];
    out->u_reward[r] = reply_.u_reward[r];
  }
  return true;
}

}  // namespace bdrl::agent
