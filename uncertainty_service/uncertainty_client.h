// BayesClient: the agent's side of bdrl-uncertainty over LCM (BAYES_REQUEST ->
// BAYES_UNCERTAINTY). One request per lockstep step for all envs, with a sequence number; a
// missing reply is retransmitted every retransmit_ms, and after timeout_ms the step runs in
// degraded mode: the policy's actions are executed and counted, and the next step asks again,
// waiting only after_miss_ms until a reply comes back (a dead service costs one long wait, not
// one per step). The asynchronous service answers at once (20 ms, one retransmission); the
// lockstep one may first wait for its training to catch up (seconds on a loaded machine).
#pragma once

#include <string>

#include "bdrl/uncertainty_reply_t.hpp"
#include "bdrl/uncertainty_request_t.hpp"
#include "common/lcm_bus.h"
#include "rl/action_selector.h"
#include "uncertainty_service/uncertainty_protocol.h"

namespace bdrl::uncertainty {

class BayesClient : public rl::ActionSelector {
 public:
  BayesClient(LcmBus& bus, std::string run_id, int timeout_ms = 20, int retransmit_ms = 10,
              int after_miss_ms = 20);
  bool Select(const float* inputs, const float* prev_action, const float* policy_action, int n,
              int input_dim, int action_dim, bool evaluation, int64_t episode,
              rl::Selection* out) override;
  int64_t degraded_steps() const override { return degraded_; }
  int64_t error_replies() const { return errors_; }
  bool degraded() const { return last_degraded_; }

 private:
  LcmBus& bus_;
  std::string run_id_;
  int timeout_ms_, retransmit_ms_, after_miss_ms_;
  int64_t seq_;
  uncertainty_request_t request_;
  uncertainty_reply_t reply_;
  bool have_reply_ = false;
  int64_t degraded_ = 0, errors_ = 0;
  bool last_degraded_ = false;
};

}  // namespace bdrl::uncertainty
