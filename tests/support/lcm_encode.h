// An LCM message's wire bytes, for tests that feed raw (or deliberately broken) messages.
#pragma once

#include <cstdint>
#include <vector>

namespace bdrl::testing {

template <typename Msg>
std::vector<uint8_t> Encode(const Msg& msg) {
  std::vector<uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

}  // namespace bdrl::testing
