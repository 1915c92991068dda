// Batched stepping over memq:// allocates nothing on the C++ heap once warm: SimClient's batch
// and decode buffers, SimEndpoint's reply buffers and LcmBus's channel names are all reused.
// (The lone-command path is checked too; LCM's own C allocations are not counted.)
#include <gtest/gtest.h>

#include <vector>

#include "common/lcm_bus.h"
#include "sim_service/sim_client.h"
#include "sim_service/sim_endpoint.h"
#include "sim_service/sim_server.h"
#include "support/counting_allocator.h"

namespace bdrl::sim {
namespace {

// Allocations over two episodes (Reset + 50 Steps each) after one warm-up episode, which must
// allocate (the buffers grow there), or the count would prove nothing.
long AllocationsOfTwoEpisodes(bool batch) {
  LcmBus bus("memq://");
  SimServerOptions server_options;
  server_options.task = TaskId::kPush;
  server_options.num_envs = 4;
  SimServer server(server_options);
  const SimEndpoint endpoint(server, bus);
  SimClientOptions options;
  options.batch = batch;
  SimClient client(bus, "bench-run-with-a-name-longer-than-sso", {0, 1, 2, 3}, options);
  const std::vector<double> actions(4 * kActionDim, 0.25);
  const std::vector<int64_t> seeds = {1, 2, 3, 4};
  const long start = bdrl::testing::Allocations();
  long before = 0;
  for (int episode = 0; episode < 3; ++episode) {
    if (episode == 1) before = bdrl::testing::Allocations();
    client.Reset(seeds);
    for (int t = 0; t < kMaxEpisodeSteps; ++t) client.Step(actions.data());
  }
  client.CheckOk();
  EXPECT_GT(before - start, 0);
  EXPECT_EQ(server.counters().Get("batches") > 0, batch);
  EXPECT_EQ(client.retransmits(), 0);
  return bdrl::testing::Allocations() - before;
}

TEST(SimBatchAllocationTest, BatchedStepAndResetDoNotAllocate) {
  EXPECT_EQ(AllocationsOfTwoEpisodes(true), 0);
}

TEST(SimBatchAllocationTest, LoneCommandStepAndResetDoNotAllocate) {
  EXPECT_EQ(AllocationsOfTwoEpisodes(false), 0);
}

TEST(SimBatchAllocationTest, CounterSeesAllocations) {
  EXPECT_TRUE(bdrl::testing::CountsAllocations());  // the replacement is really in use
}

}  // namespace
}  // namespace bdrl::sim
