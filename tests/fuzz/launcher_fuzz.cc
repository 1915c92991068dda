// bdrl-launch's heartbeat intake: a HEARTBEAT validated, decoded and judged by HeartbeatGate
// against the run and the service the launcher started; nothing crashes it, and a beat of
// another run is never accepted.
#include <string>

#include "fuzz/fuzz_input.h"
#include "launcher/heartbeat_gate.h"
#include "lcmtypes/lcm_validate.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static bdrl::launcher::HeartbeatGate* gate = new bdrl::launcher::HeartbeatGate();
  const bdrl::fuzz::FuzzInput in(data, size);
  bdrl::heartbeat_t beat;
  if (!bdrl::DecodeLcm(in.payload, in.payload_size, &beat).ok()) return 0;
  const char* services[] = {"sim", "agent", "uncertainty", "logger", "render"};
  const std::string service = services[in.selector % 5];
  const auto verdict = gate->Check(beat, "fuzz-run", service);
  if (beat.run_id != "fuzz-run") {
    bdrl::fuzz::Require(verdict != bdrl::launcher::HeartbeatGate::Verdict::kAccepted,
                        "a beat of another run is not accepted");
  }
  if (in.selector & 0x80) gate->Forget(beat.pid);
  return 0;
}
