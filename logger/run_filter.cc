#include "logger/run_filter.h"

#include <cstdint>

#include "lcmtypes/lcm_validate.h"

namespace bdrl::logger {
namespace {

constexpr size_t kRunIdOffset = 16;  // fingerprint (8) + utime (8)

uint64_t BigEndian(const uint8_t* bytes, int count) {
  uint64_t value = 0;
  for (int i = 0; i < count; ++i) value = (value << 8) | bytes[i];
  return value;
}

bool EndsWith(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The run id of bytes that passed validation as a bdrl type; the bounds are checked again so
// that a type breaking the `utime, run_id` convention cannot make this read past the end.
std::optional<std::string> RunIdOfValid(const void* data, size_t size) {
  const auto* bytes = static_cast<const uint8_t*>(data);
  if (size < kRunIdOffset + 4) return std::nullopt;
  // LCM string: int32 length including the NUL, the bytes, the NUL.
  const auto length = static_cast<uint32_t>(BigEndian(bytes + kRunIdOffset, 4));
  if (length == 0 || length > size - kRunIdOffset - 4) return std::nullopt;
  const auto* text = reinterpret_cast<const char*>(bytes + kRunIdOffset + 4);
  return std::string(text, length - 1);
}

}  // namespace

std::optional<std::string> PeekRunId(const void* data, size_t size) {
  bool known = false;
  if (!ValidateAnyLcm(data, size, &known).ok()) return std::nullopt;
  return RunIdOfValid(data, size);
}

RunMatch MatchRun(const std::string& run_id, const std::string& channel, const void* data,
                  size_t size) {
  bool known = false;
  const bool valid = ValidateAnyLcm(data, size, &known).ok();
  if (known && !valid) return RunMatch::kUnreadable;
  if (run_id.empty() || EndsWith(channel, "_" + run_id) || !known) return RunMatch::kThisRun;
  const auto message_run = RunIdOfValid(data, size);
  if (!message_run) return RunMatch::kUnreadable;
  return message_run->empty() || *message_run == run_id ? RunMatch::kThisRun : RunMatch::kOtherRun;
}

bool BelongsToRun(const std::string& run_id, const std::string& channel, const void* data,
                  size_t size) {
  return MatchRun(run_id, channel, data, size) == RunMatch::kThisRun;
}

}  // namespace bdrl::logger
