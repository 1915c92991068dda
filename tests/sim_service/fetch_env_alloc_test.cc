// The env's hot path (Step, Reset) allocates nothing on the C++ heap after construction.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "sim_service/fetch_env.h"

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

TEST(FetchEnvAllocationTest, StepAndResetDoNotAllocate) {
  for (TaskId task : {TaskId::kReach, TaskId::kPush, TaskId::kPickAndPlace, TaskId::kSlide}) {
    FetchEnv env(task);
    env.Reset(1);
    const std::array<double, kActionDim> a{0.3, -0.2, 0.1, 0.5};
    env.Step(a.data());  // warm up
    const long before = g_allocations.load();
    for (int episode = 0; episode < 3; ++episode) {
      env.Reset(static_cast<uint64_t>(episode));
      for (int s = 0; s < kMaxEpisodeSteps; ++s) env.Step(a.data());
    }
    EXPECT_EQ(g_allocations.load() - before, 0) << env.params().name;
  }
}

TEST(FetchEnvAllocationTest, CounterSeesAllocations) {
  const long before = g_allocations.load();
  std::vector<double> v;
  v.resize(16);                           // through std::allocator, as the env's buffers would
  void* volatile p = ::operator new(16);  // a direct call cannot be elided
  ::operator delete(p);
  EXPECT_GT(g_allocations.load(), before);  // the replacement is really in use
}

}  // namespace
}  // namespace bdrl::sim
