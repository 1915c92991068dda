// bdrl-sim's receive path as the service runs it: raw bytes on SIM_COMMAND and
// SIM_COMMAND_BATCH through LcmBus (in-process memq://) into SimEndpoint, its wire checks and
// SimServer with the real Reach model. Nothing a message holds may crash it.
#include <memory>
#include <stdexcept>

#include "common/lcm_bus.h"
#include "fuzz/fuzz_input.h"
#include "sim_service/sim_endpoint.h"
#include "sim_service/sim_protocol.h"
#include "sim_service/sim_server.h"

namespace {

struct Sim {
  Sim() : server(Options()), bus("memq://"), endpoint(server, bus) {}
  static bdrl::sim::SimServerOptions Options() {
    bdrl::sim::SimServerOptions o;
    o.num_envs = 2;
    return o;
  }
  bdrl::sim::SimServer server;
  bdrl::LcmBus bus;
  bdrl::sim::SimEndpoint endpoint;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static Sim* sim = new Sim();
  const bdrl::fuzz::FuzzInput in(data, size);
  const char* channel =
      in.selector % 2 == 0 ? bdrl::sim::kSimCommandBatchChannel : bdrl::sim::kSimCommandChannel;
  try {
    sim->bus.PublishRaw(channel, in.payload, static_cast<int>(in.payload_size));
  } catch (const std::runtime_error&) {
    return 0;  // LCM refuses to send it (not a receive-side case)
  }
  while (sim->bus.Handle(0) > 0) {
  }
  bdrl::fuzz::Require(sim->bus.handler_errors() == 0, "no handler throws");
  return 0;
}
