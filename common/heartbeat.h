// The heartbeat of a service (heartbeat_t on HEARTBEAT): 1 Hz and on every state change,
// carrying the service's counters. No LCM here: Tick() publishes through any bus with
// Publish(channel, msg).
#pragma once

#include <cstdint>
#include <string>

#include "bdrl/heartbeat_t.hpp"
#include "common/counters.h"

namespace bdrl {

inline constexpr const char* kHeartbeatChannel = "HEARTBEAT";

namespace heartbeat_detail {
// A keyed bus's drops (LcmBus::bad_tag) as the counter bad_tag; nothing for other buses.
template <typename Bus>
auto AddBusCounters(const Bus& bus, heartbeat_t* msg, int)
    -> decltype(bus.bad_tag(), bus.tagged(), void()) {
  if (!bus.tagged()) return;
  msg->counter_names.push_back("bad_tag");
  msg->counter_values.push_back(bus.bad_tag());
  msg->num_counters = static_cast<int32_t>(msg->counter_names.size());
}
template <typename Bus>
void AddBusCounters(const Bus&, heartbeat_t*, long) {}
}  // namespace heartbeat_detail

class Heartbeat {
 public:
  Heartbeat(std::string service, std::string instance, std::string run_id, double period_s = 1.0);

  // Returns true when state or message changed (the next Tick then publishes at once).
  bool SetState(int8_t state, const std::string& message);
  int8_t state() const { return state_; }
  // True when a beat is due at monotonic time `now_s` (period elapsed or state changed).
  bool Due(double now_s) const;
  // Builds the next beat and advances seq; `rate_hz` is the service's work rate.
  heartbeat_t Build(double now_s, const CounterSet& counters, double rate_hz);

  template <typename Bus>
  bool Tick(Bus& bus, double now_s, const CounterSet& counters, double rate_hz) {
    if (!Due(now_s)) return false;
    heartbeat_t msg = Build(now_s, counters, rate_hz);
    heartbeat_detail::AddBusCounters(bus, &msg, 0);
    bus.Publish(kHeartbeatChannel, msg);
    return true;
  }

 private:
  std::string service_, instance_, run_id_;
  double period_s_;
  double start_s_;
  double last_beat_s_ = -1e300;
  int64_t seq_ = 0;
  int8_t state_ = heartbeat_t::STATE_STARTING;
  std::string message_ = "starting";
  bool changed_ = true;
};

}  // namespace bdrl
