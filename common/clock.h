// Wall and monotonic clocks in the units the messages use.
#pragma once

#include <cstdint>

namespace bdrl {

// Wall clock, microseconds since the Unix epoch (the utime of every message).
int64_t WallMicros();
// Monotonic clock, seconds, for rates, timeouts and periods.
double MonotonicSeconds();

}  // namespace bdrl
