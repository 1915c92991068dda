// The bdrl-uncertainty wire protocol: channel names, building an uncertainty request from the
// trainer's step and reading its reply into a Selection. Shared by the LCM client (BayesClient)
// and in-process tests, so both speak the same message the same way. Allocation-free once the
// message has held n rows.
#pragma once

#include <cstdint>

#include "bdrl/uncertainty_reply_t.hpp"
#include "bdrl/uncertainty_request_t.hpp"
#include "rl/action_selector.h"

namespace bdrl::uncertainty {

inline constexpr const char* kBayesRequestChannel = "BAYES_REQUEST";
inline constexpr const char* kBayesReplyChannel = "BAYES_UNCERTAINTY";
// Training episodes (episode_data_t) the agent re-sends to a restarted bdrl-uncertainty: those
// from the count its heartbeat says it holds (counter episodes_held) on.
inline constexpr const char* kEpisodeResendChannel = "AGENT_EPISODE_RESEND";

// Fills every field but utime, run_id and seq.
void FillUncertaintyRequest(const float* inputs, const float* prev_action,
                            const float* policy_action, int n, int input_dim, int action_dim,
                            bool evaluation, int64_t episode, uncertainty_request_t* request);

// Starts `out` as the policy's actions (source policy, zero uncertainties); if `reply` is usable
// (OK or warming up, matching sizes) copies its actions (finite ones, clamped to [-1, 1]),
// sources and uncertainties and returns true. Returns false otherwise: the step is degraded.
bool ApplyUncertaintyReply(const uncertainty_reply_t* reply, const float* policy_action, int n,
                           int action_dim, rl::Selection* out);

}  // namespace bdrl::uncertainty
