#include "common/heartbeat.h"

#include <unistd.h>

#include <utility>

#include "common/clock.h"

namespace bdrl {

Heartbeat::Heartbeat(std::string service, std::string instance, std::string run_id, double period_s)
    : service_(std::move(service)),
      instance_(std::move(instance)),
      run_id_(std::move(run_id)),
      period_s_(period_s),
      start_s_(MonotonicSeconds()) {}

bool Heartbeat::SetState(int8_t state, const std::string& message) {
  if (state == state_ && message == message_) return false;
  state_ = state;
  message_ = message;
  changed_ = true;
  return true;
}

bool Heartbeat::Due(double now_s) const { return changed_ || now_s - last_beat_s_ >= period_s_; }

heartbeat_t Heartbeat::Build(double now_s, const CounterSet& counters, double rate_hz) {
  heartbeat_t msg;
  msg.utime = WallMicros();
  msg.run_id = run_id_;
  msg.service = service_;
  msg.instance = instance_;
  msg.pid = static_cast<int32_t>(getpid());
  msg.seq = seq_++;
  msg.state = state_;
  msg.message = message_;
  msg.period_s = period_s_;
  msg.uptime_s = now_s - start_s_;
  msg.rate_hz = rate_hz;
  msg.num_counters = static_cast<int32_t>(counters.names().size());
  msg.counter_names = counters.names();
  msg.counter_values = counters.values();
  last_beat_s_ = now_s;
  changed_ = false;
  return msg;
}

}  // namespace bdrl
