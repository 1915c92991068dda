// Batched stepping over memq:// allocates nothing on the C++ heap once warm: SimClient's batch
// and decode buffers, SimEndpoint's reply buffers and LcmBus's channel names are all reused.
// (The lone-command path is checked too; LCM's own C allocations are not counted.)
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "common/lcm_bus.h"
#include "sim_service/sim_client.h"
#include "sim_service/sim_endpoint.h"
#include "sim_service/sim_server.h"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

// Counting replacements of the global allocation functions (this test binary only). They pair
// malloc with free by design; GCC's inliner mistakes that for a new/free mismatch.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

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
  const long start = g_allocations.load();
  long before = 0;
  for (int episode = 0; episode < 3; ++episode) {
    if (episode == 1) before = g_allocations.load();
    client.Reset(seeds);
    for (int t = 0; t < kMaxEpisodeSteps; ++t) client.Step(actions.data());
  }
  client.CheckOk();
  EXPECT_GT(before - start, 0);
  EXPECT_EQ(server.counters().Get("batches") > 0, batch);
  EXPECT_EQ(client.retransmits(), 0);
  return g_allocations.load() - before;
}

TEST(SimBatchAllocationTest, BatchedStepAndResetDoNotAllocate) {
  EXPECT_EQ(AllocationsOfTwoEpisodes(true), 0);
}

TEST(SimBatchAllocationTest, LoneCommandStepAndResetDoNotAllocate) {
  EXPECT_EQ(AllocationsOfTwoEpisodes(false), 0);
}

TEST(SimBatchAllocationTest, CounterSeesAllocations) {
  const long before = g_allocations.load();
  void* volatile p = ::operator new(16);  // a direct call cannot be elided
  ::operator delete(p);
  EXPECT_GT(g_allocations.load(), before);  // the replacement is really in use
}

}  // namespace
}  // namespace bdrl::sim
