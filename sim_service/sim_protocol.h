// The bdrl-sim wire protocol: channel names, size limits, and the checks of an encoded command
// message made before it is decoded. The generated decode sizes each array from the count in
// the message before reading it, so an unchecked count (2^31 actions or commands in a 100-byte
// message) would allocate gigabytes; these checks walk the bytes without allocating.
#pragma once

namespace bdrl::sim {

inline constexpr const char* kSimCommandChannel = "SIM_COMMAND";
inline constexpr const char* kSimObservationChannel = "SIM_OBSERVATION";
inline constexpr const char* kSimCommandBatchChannel = "SIM_COMMAND_BATCH";
inline constexpr const char* kSimObservationBatchChannel = "SIM_OBSERVATION_BATCH";
inline constexpr const char* kSimStateChannel = "SIM_STATE";

// Larger command messages are dropped unread (docs/messages.md: messages stay under 64 KB).
inline constexpr int kMaxMessageBytes = 64 * 1024;
// Commands per sim_batch_command_t: 64 replies of an object task take about 25 KB.
inline constexpr int kMaxBatchCommands = 64;

enum class WireStatus {
  kOk,
  kOversized,  // over kMaxMessageBytes
  kWrongType,  // the fingerprint is not the channel's type
  kMalformed,  // a count or a string length disagrees with the bytes, or is out of range
};

// A sim_command_t (SIM_COMMAND) whose lengths fit in its bytes; bytes left over are allowed,
// as the decoder allows them.
WireStatus CheckCommandWire(const void* data, int size);

// A sim_batch_command_t (SIM_COMMAND_BATCH) of 1 to kMaxBatchCommands commands whose lengths
// account for exactly its bytes (and, tagged, the message-tag trailer after them).
WireStatus CheckBatchCommandWire(const void* data, int size);

// num_observations of an encoded sim_batch_observation_t, or -1 when the bytes are not one.
int PeekBatchObservationCount(const void* data, int size);

}  // namespace bdrl::sim
