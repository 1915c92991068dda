#include "uncertainty_service/uncertainty_client.h"

#include "uncertainty_service/uncertainty_protocol.h"

#include <algorithm>
#include <cmath>

#include "common/clock.h"

namespace bdrl::uncertainty {

BayesClient::BayesClient(LcmBus& bus, std::string run_id, int timeout_ms, int retransmit_ms,
                         int after_miss_ms)
    : bus_(bus),
      run_id_(std::move(run_id)),
      timeout_ms_(std::max(1, timeout_ms)),
      retransmit_ms_(std::max(1, retransmit_ms)),
      after_miss_ms_(std::max(1, after_miss_ms)),
      seq_(WallMicros()) {
  bus_.Subscribe<uncertainty_reply_t>(
      kBayesReplyChannel,
      [this](const std::string&, const uncertainty_reply_t& reply) {
        if (reply.run_id != run_id_ || reply.seq != request_.seq) return;  // late or foreign
        reply_ = reply;
        have_reply_ = true;
      },
      nullptr, 4);
}

bool BayesClient::Select(const float* inputs, const float* prev_action, const float* policy_action,
                         int n, int input_dim, int action_dim, bool evaluation, int64_t episode,
                         rl::Selection* out) {
  request_.utime = WallMicros();
  request_.run_id = run_id_;
  request_.seq = ++seq_;
  FillUncertaintyRequest(inputs, prev_action, policy_action, n, input_dim, action_dim, evaluation,
                         episode, &request_);
  have_reply_ = false;
  const double end = MonotonicSeconds() +
                     (last_degraded_ ? std::min(after_miss_ms_, timeout_ms_) : timeout_ms_) * 1e-3;
  for (double now = MonotonicSeconds(); !have_reply_ && now < end; now = MonotonicSeconds()) {
    bus_.Publish(kBayesRequestChannel, request_);
    const double deadline = std::min(end, now + retransmit_ms_ * 1e-3);
    while (!have_reply_ && MonotonicSeconds() < deadline) bus_.Handle(1);
  }
  const bool usable =
      ApplyUncertaintyReply(have_reply_ ? &reply_ : nullptr, policy_action, n, action_dim, out);
  if (have_reply_ && !usable) ++errors_;
  last_degraded_ = !usable;
  if (!usable) ++degraded_;
  return usable;
}

}  // namespace bdrl::uncertainty
