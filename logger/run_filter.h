// Which run a raw LCM message belongs to, without decoding it fully. Every top-level bdrl
// message starts with `int64_t utime; string run_id` (docs/messages.md), so after the 8-byte
// fingerprint of a known bdrl type the run id is at a fixed place.
#pragma once

#include <cstddef>
#include <optional>
#include <string>

#include "lcmtypes/lcm_validate.h"

namespace bdrl::logger {

// Channels of the messages the logger and the dashboard decode.
inline constexpr const char* kEpisodeChannel = "AGENT_EPISODE";
// The agent's networks (policy_snapshot_t, about 1.7 MB each): not written to the event log,
// which would grow by that much every uncertainty.snapshot_every episodes.
inline constexpr const char* kPolicySnapshotChannel = "AGENT_POLICY_SNAPSHOT";
inline constexpr const char* kAgentTrainChannel = "AGENT_TRAIN";
inline constexpr const char* kBayesTrainChannel = "BAYES_TRAIN";
inline constexpr const char* kEvalChannel = "AGENT_EVAL";
inline constexpr const char* kVideoChannel = "RENDER_VIDEO";
inline constexpr const char* kSelfTestChannel = lcm_wire::kSelfTestChannel;

// The run id of an encoded bdrl message, or nullopt when the fingerprint is not a bdrl type
// or the bytes fail validation as that type (lcmtypes/lcm_validate.h).
std::optional<std::string> PeekRunId(const void* data, size_t size);

enum class RunMatch {
  kThisRun,     // keep
  kOtherRun,    // another run's: drop (counter filtered)
  kUnreadable,  // a bdrl fingerprint on bytes that fail validation: drop (decode_error)
};

// kThisRun when a message on `channel` with these bytes may belong to `run_id`: its run id is
// `run_id` or "" (a shared service), or the channel ends with "_" + run_id, or it is not a
// bdrl type (it cannot be attributed, so it is kept). An empty `run_id` accepts every
// readable message. A bdrl message whose bytes are not a valid encoding is kUnreadable
// whatever the run id or channel: its run id cannot be trusted, nor can a decoder be.
RunMatch MatchRun(const std::string& run_id, const std::string& channel, const void* data,
                  size_t size);

// MatchRun(...) == RunMatch::kThisRun.
bool BelongsToRun(const std::string& run_id, const std::string& channel, const void* data,
                  size_t size);

}  // namespace bdrl::logger
