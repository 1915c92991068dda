#include "logger/run_filter.h"

#include <array>
#include <cstdint>

#include "bdrl/episode_data_t.hpp"
#include "bdrl/episode_summary_t.hpp"
#include "bdrl/evaluation_result_t.hpp"
#include "bdrl/heartbeat_t.hpp"
#include "bdrl/sim_batch_command_t.hpp"
#include "bdrl/sim_batch_observation_t.hpp"
#include "bdrl/sim_command_t.hpp"
#include "bdrl/sim_observation_t.hpp"
#include "bdrl/sim_state_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "bdrl/uncertainty_reply_t.hpp"
#include "bdrl/uncertainty_request_t.hpp"
#include "bdrl/video_t.hpp"

namespace bdrl::logger {
namespace {

constexpr size_t kRunIdOffset = 16;  // fingerprint (8) + utime (8)

bool IsBdrlFingerprint(uint64_t fingerprint) {
  static const std::array<uint64_t, 13> kKnown = {
      static_cast<uint64_t>(episode_data_t::getHash()),
      static_cast<uint64_t>(episode_summary_t::getHash()),
      static_cast<uint64_t>(evaluation_result_t::getHash()),
      static_cast<uint64_t>(heartbeat_t::getHash()),
      static_cast<uint64_t>(sim_batch_command_t::getHash()),
      static_cast<uint64_t>(sim_batch_observation_t::getHash()),
      static_cast<uint64_t>(sim_command_t::getHash()),
      static_cast<uint64_t>(sim_observation_t::getHash()),
      static_cast<uint64_t>(sim_state_t::getHash()),
      static_cast<uint64_t>(training_stats_t::getHash()),
      static_cast<uint64_t>(uncertainty_reply_t::getHash()),
      static_cast<uint64_t>(uncertainty_request_t::getHash()),
      static_cast<uint64_t>(video_t::getHash())};
  for (uint64_t known : kKnown) {
    if (known == fingerprint) return true;
  }
  return false;
}

uint64_t BigEndian(const uint8_t* bytes, int count) {
  uint64_t value = 0;
  for (int i = 0; i < count; ++i) value = (value << 8) | bytes[i];
  return value;
}

bool EndsWith(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

std::optional<std::string> PeekRunId(const void* data, size_t size) {
  const auto* bytes = static_cast<const uint8_t*>(data);
  if (size < kRunIdOffset + 4 || !IsBdrlFingerprint(BigEndian(bytes, 8))) return std::nullopt;
  // LCM string: int32 length including the NUL, the bytes, the NUL.
  const auto length = static_cast<uint32_t>(BigEndian(bytes + kRunIdOffset, 4));
  if (length == 0 || length > size - kRunIdOffset - 4) return std::nullopt;
  const auto* text = reinterpret_cast<const char*>(bytes + kRunIdOffset + 4);
  return std::string(text, length - 1);
}

bool BelongsToRun(const std::string& run_id, const std::string& channel, const void* data,
                  size_t size) {
  if (run_id.empty() || EndsWith(channel, "_" + run_id)) return true;
  const auto message_run = PeekRunId(data, size);
  return !message_run || message_run->empty() || *message_run == run_id;
}

}  // namespace bdrl::logger
