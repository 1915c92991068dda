// SimEndpoint: bdrl-sim's LCM side. Takes commands from SIM_COMMAND and SIM_COMMAND_BATCH,
// drops oversized and malformed messages before decoding them (counted on the SimServer), and
// publishes the replies: one sim_observation_t per command, one sim_batch_observation_t per
// batch (more only when the replies would not fit in 64 KB), SIM_STATE for recorded episodes.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/lcm_bus.h"
#include "sim_service/sim_server.h"

namespace bdrl::sim {

class SimEndpoint {
 public:
  // Subscribes on `bus`; both must outlive the endpoint.
  SimEndpoint(SimServer& server, LcmBus& bus);
  ~SimEndpoint();
  SimEndpoint(const SimEndpoint&) = delete;
  SimEndpoint& operator=(const SimEndpoint&) = delete;

 private:
  void OnCommand(const void* data, int size);
  void OnBatch(const void* data, int size);
  void PublishBatchReply();
  // Counts a dropped message on the server and logs the first few drops.
  void Drop(const char* counter, const char* channel, int size);
  void LogDrop(const char* reason, const char* channel, int size);

  SimServer& server_;
  LcmBus& bus_;
  // Built once: these names are too long for the short-string buffer, and Publish takes a
  // std::string, so a per-message conversion would allocate.
  const std::string observation_channel_ = kSimObservationChannel;
  const std::string batch_reply_channel_ = kSimObservationBatchChannel;
  const std::string state_channel_ = kSimStateChannel;
  // Decode and reply buffers, reused for every message.
  sim_command_t command_;
  sim_observation_t reply_;
  sim_state_t state_;
  sim_batch_command_t batch_;
  sim_batch_observation_t batch_reply_;
  sim_batch_observation_t part_;  // a share of batch_reply_ when it is over 64 KB
  std::vector<sim_state_t> states_;
  int64_t drops_logged_ = 0;
  std::vector<int> subscriptions_;
};

}  // namespace bdrl::sim
