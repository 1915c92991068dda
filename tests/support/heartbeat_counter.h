// A named counter of a heartbeat, for tests that watch services' heartbeats.
#pragma once

#include <cstdint>
#include <string>

#include "bdrl/heartbeat_t.hpp"

namespace bdrl::testing {

// The value of counter `name` in `beat`, or -1 when the beat does not carry it.
inline int64_t HeartbeatCounter(const heartbeat_t& beat, const std::string& name) {
  for (size_t i = 0; i < beat.counter_names.size() && i < beat.counter_values.size(); ++i) {
    if (beat.counter_names[i] == name) return beat.counter_values[i];
  }
  return -1;
}

}  // namespace bdrl::testing
