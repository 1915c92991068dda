// Handles LCM messages until a condition holds or a timeout passes: how multi-process tests
// wait for a peer (never a sleep).
#pragma once

#include <sys/wait.h>

#include "common/clock.h"
#include "common/lcm_bus.h"
#include "support/child_process.h"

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

// Handles the messages already on their way until none came for quiet_s (2 s at most): what a
// process sent in its last moments, such as its final heartbeat, is read after it exited.
inline void HandleQueued(LcmBus& bus, double quiet_s = 0.25) {
  const double give_up = MonotonicSeconds() + 2.0;
  double last = MonotonicSeconds();
  while (MonotonicSeconds() - last < quiet_s && MonotonicSeconds() < give_up) {
    if (bus.Handle(20) > 0) last = MonotonicSeconds();
  }
}

// Handles messages until `child` exited, then the ones still on their way (HandleQueued).
// Returns its exit code, 128 + the signal that ended it, or -1 when it ran past timeout_s.
inline int HandleUntilExit(LcmBus& bus, ChildProcess& child, double timeout_s) {
  const auto exited = [&] { return !child.running(); };
  if (!HandleUntil(bus, exited, timeout_s)) return -1;
  const int status = child.Stop();
  HandleQueued(bus);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace bdrl::testing
