// Building an uncertainty request from the trainer's step and reading its reply into a
// Selection: shared by the LCM client (BayesClient) and the in-process selector, so both
// speak the same message the same way. Allocation-free once the message has held n rows.
#pragma once

#include <cstdint>

#include "agent_service/action_selector.h"
#include "bdrl/uncertainty_reply_t.hpp"
#include "bdrl/uncertainty_request_t.hpp"

namespace bdrl::agent {

// Fills every field but utime, run_id and seq.
void FillUncertaintyRequest(const float* inputs, const float* prev_action,
                            const float* policy_action, int n, int input_dim, int action_dim,
                            bool evaluation, int64_t episode, uncertainty_request_t* request);

// Starts `out` as the policy's actions (source policy, zero uncertainties); if `reply` is usable
// (OK or warming up, matching sizes) copies its actions (finite ones, clamped to [-1, 1]),
// sources and uncertainties and returns true. Returns false otherwise: the step is degraded.
bool ApplyUncertaintyReply(const uncertainty_reply_t* reply, const float* policy_action, int n,
                           int action_dim, Selection* out);

}  // namespace bdrl::agent
