// bdrl-agent's receive paths that act on a peer's numbers: a BAYES_UNCERTAINTY reply applied to
// the policy's actions (what reaches the sim must be finite and in [-1, 1], one row per env),
// and the batch-observation count peeked before a SIM_OBSERVATION_BATCH is decoded.
#include <cmath>
#include <vector>

#include "fuzz/fuzz_input.h"
#include "lcmtypes/lcm_validate.h"
#include "sim_service/sim_protocol.h"
#include "uncertainty_service/uncertainty_protocol.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const bdrl::fuzz::FuzzInput in(data, size);
  if (in.selector % 2 == 0) {
    bdrl::uncertainty_reply_t reply;
    if (!bdrl::DecodeLcm(in.payload, in.payload_size, &reply).ok()) return 0;
    constexpr int kAct = 4;
    for (int n : {1, 2, reply.num_envs}) {
      if (n < 1 || n > 256) continue;
      const std::vector<float> policy(static_cast<size_t>(n * kAct), 0.5f);
      bdrl::rl::Selection out;
      bdrl::uncertainty::ApplyUncertaintyReply(&reply, policy.data(), n, kAct, &out);
      bdrl::fuzz::Require(
          out.action.size() == policy.size() && out.source.size() == static_cast<size_t>(n),
          "one selection row per env");
      for (float a : out.action) {
        bdrl::fuzz::Require(std::isfinite(a) && std::fabs(a) <= 1.0f, "executed actions");
      }
    }
  } else {
    const int count =
        bdrl::sim::PeekBatchObservationCount(in.payload, static_cast<int>(in.payload_size));
    bdrl::sim_batch_observation_t batch;
    if (bdrl::DecodeLcm(in.payload, in.payload_size, &batch).ok()) {
      bdrl::fuzz::Require(count == batch.num_observations, "the peeked count is the decoded count");
    }
  }
  return 0;
}
