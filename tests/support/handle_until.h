// Handles LCM messages until a condition holds or a timeout passes: how multi-process tests
// wait for a peer (never a sleep).
#pragma once

#include "common/clock.h"
#include "common/lcm_bus.h"

namespace bdrl::testing {

// True when done() held before timeout_s seconds; handles messages in 20 ms polls meanwhile.
template <typename Predicate>
bool HandleUntil(LcmBus& bus, Predicate done, double timeout_s) {
  const double deadline = MonotonicSeconds() + timeout_s;
  while (!done()) {
    if (MonotonicSeconds() > deadline) return false;
    bus.Handle(20);
  }
  return true;
}

}  // namespace bdrl::testing
