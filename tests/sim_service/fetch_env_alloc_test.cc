// The env's hot path (Step, Reset) allocates nothing on the C++ heap after construction.
#include <gtest/gtest.h>

#include <array>

#include "sim_service/fetch_env.h"
#include "support/counting_allocator.h"

namespace bdrl::sim {
namespace {

TEST(FetchEnvAllocationTest, StepAndResetDoNotAllocate) {
  for (TaskId task : {TaskId::kReach, TaskId::kPush, TaskId::kPickAndPlace, TaskId::kSlide}) {
    FetchEnv env(task);
    env.Reset(1);
    const std::array<double, kActionDim> a{0.3, -0.2, 0.1, 0.5};
    env.Step(a.data());  // warm up
    const long before = bdrl::testing::Allocations();
    for (int episode = 0; episode < 3; ++episode) {
      env.Reset(static_cast<uint64_t>(episode));
      for (int s = 0; s < kMaxEpisodeSteps; ++s) env.Step(a.data());
    }
    EXPECT_EQ(bdrl::testing::Allocations() - before, 0) << env.params().name;
  }
}

TEST(FetchEnvAllocationTest, CounterSeesAllocations) {
  EXPECT_TRUE(bdrl::testing::CountsAllocations());  // the replacement is really in use
}

}  // namespace
}  // namespace bdrl::sim
