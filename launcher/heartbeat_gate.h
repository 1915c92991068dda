// HeartbeatGate: which heartbeats of the launcher's children count as signs of life. A
// heartbeat that claims a child's pid passes when it carries the run's id and, for a child whose
// heartbeat service is known, that service, and when nothing in it goes backwards against the
// last accepted beat of that pid: seq rises, uptime and every named counter do not fall. With
// message tags off this is all the launcher can check; it stops a forger who guesses or replays
// a beat, not one who copies the newest beat and raises its seq (docs/reliability.md). A beat
// that raises rolled_back_episodes may lower other counters: the service rolled back.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "bdrl/heartbeat_t.hpp"

namespace bdrl::launcher {

class HeartbeatGate {
 public:
  // A beat that raises this counter may lower the others (a declared rollback); it may not
  // fall itself.
  static constexpr const char* kRollBackCounter = "rolled_back_episodes";

  enum class Verdict { kAccepted, kWrongRun, kWrongService, kBackwards };

  // `service` is what the child's heartbeat must name ("" = any). Accepted beats become the new
  // reference for their pid.
  Verdict Check(const heartbeat_t& beat, const std::string& run_id, const std::string& service);
  // A restarted child gets a new pid; the old one's reference can go.
  void Forget(int pid) { last_.erase(pid); }

  int64_t rejected() const { return rejected_; }
  static const char* Describe(Verdict verdict);

 private:
  struct Last {
    int64_t seq = 0;
    double uptime_s = 0.0;
    std::map<std::string, int64_t> counters;
  };
  std::map<int, Last> last_;
  int64_t rejected_ = 0;
};

}  // namespace bdrl::launcher
