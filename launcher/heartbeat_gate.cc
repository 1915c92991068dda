#include "launcher/heartbeat_gate.h"

namespace bdrl::launcher {

const char* HeartbeatGate::Describe(Verdict verdict) {
  switch (verdict) {
    case Verdict::kAccepted:
      return "accepted";
    case Verdict::kWrongRun:
      return "another run's id";
    case Verdict::kWrongService:
      return "another service's name";
    case Verdict::kBackwards:
      return "seq, uptime or a counter going backwards";
  }
  return "?";
}

HeartbeatGate::Verdict HeartbeatGate::Check(const heartbeat_t& beat, const std::string& run_id,
                                            const std::string& service) {
  Verdict verdict = Verdict::kAccepted;
  const auto it = last_.find(beat.pid);
  if (beat.run_id != run_id) {
    verdict = Verdict::kWrongRun;
  } else if (!service.empty() && beat.service != service) {
    verdict = Verdict::kWrongService;
  } else if (it != last_.end()) {
    const Last& last = it->second;
    bool backwards = beat.seq <= last.seq || !(beat.uptime_s >= last.uptime_s);
    // A service that rolled its state back (bdrl-uncertainty when the agent resumed from an
    // older checkpoint) says so by raising this counter; that beat may lower the others.
    const auto rolled = last.counters.find(kRollBackCounter);
    bool rolled_back = false;
    for (size_t i = 0; i < beat.counter_names.size() && i < beat.counter_values.size(); ++i) {
      if (beat.counter_names[i] == kRollBackCounter) {
        rolled_back = beat.counter_values[i] > (rolled == last.counters.end() ? 0 : rolled->second);
      }
    }
    for (size_t i = 0;
         !backwards && i < beat.counter_names.size() && i < beat.counter_values.size(); ++i) {
      const auto found = last.counters.find(beat.counter_names[i]);
      backwards = found != last.counters.end() && beat.counter_values[i] < found->second &&
                  (!rolled_back || beat.counter_names[i] == kRollBackCounter);
    }
    if (backwards) verdict = Verdict::kBackwards;
  }
  if (verdict != Verdict::kAccepted) {
    ++rejected_;
    return verdict;
  }
  Last& last = last_[beat.pid];
  last.seq = beat.seq;
  last.uptime_s = beat.uptime_s;
  for (size_t i = 0; i < beat.counter_names.size() && i < beat.counter_values.size(); ++i) {
    last.counters[beat.counter_names[i]] = beat.counter_values[i];
  }
  return verdict;
}

}  // namespace bdrl::launcher
