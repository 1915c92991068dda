// Update() and Act() of DDPG, TD3, SAC (also with TQC critics) and PPO allocate nothing after
// warm-up. Eigen allocates with malloc directly, so this binary counts malloc calls (glibc's
// __libc_malloc behind it); under AddressSanitizer, which owns malloc, the tests are skipped.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <memory>
#include <vector>

#include "agent_service/algorithms/ddpg.h"
#include "agent_service/algorithms/ppo.h"
#include "agent_service/algorithms/sac.h"
#include "agent_service/algorithms/td3.h"
#include "agent_service/algorithms/tqc.h"

#if defined(__SANITIZE_ADDRESS__)
#define BDRL_COUNT_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define BDRL_COUNT_MALLOC 0
#endif
#endif
#ifndef BDRL_COUNT_MALLOC
#define BDRL_COUNT_MALLOC 1
#endif

namespace {
std::atomic<long> g_mallocs{0};
}  // namespace

#if BDRL_COUNT_MALLOC
extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* malloc(std::size_t size) noexcept {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
#endif

namespace bdrl::agent {
namespace {

constexpr int kIn = 28, kAct = 4, kBatch = 64;

std::vector<float> Random(size_t n, uint64_t seed) {
  nn::Rng rng(seed);
  std::vector<float> v(n);
  for (float& x : v) x = nn::Uniform(rng, -1.0f, 1.0f);
  return v;
}

TEST(AlgorithmAllocationTest, CounterSeesEigenAllocations) {
  if (!BDRL_COUNT_MALLOC) GTEST_SKIP() << "AddressSanitizer owns malloc";
  const long before = g_mallocs.load();
  nn::Matrix m(64, 64);
  m.setZero();
  EXPECT_GT(g_mallocs.load(), before);
}

TEST(AlgorithmAllocationTest, OffPolicyUpdateAndActDoNotAllocate) {
  if (!BDRL_COUNT_MALLOC) GTEST_SKIP() << "AddressSanitizer owns malloc";
  const std::vector<float> inputs = Random(kBatch * kIn, 1), next = Random(kBatch * kIn, 2);
  const std::vector<float> actions = Random(kBatch * kAct, 3), rewards(kBatch, -1.0f);
  const NormalizedBatch batch{kBatch, inputs.data(), next.data(), actions.data(), rewards.data()};
  std::vector<std::unique_ptr<OffPolicyAlgorithm>> algos;
  DdpgConfig ddpg;
  ddpg.hidden = {64, 64};
  Td3Config td3;
  td3.hidden = {64, 64};
  SacConfig sac;
  sac.hidden = {64, 64};
  algos.push_back(std::make_unique<Ddpg>(kIn, kAct, ddpg, 1));
  algos.push_back(std::make_unique<Td3>(kIn, kAct, td3, 1));
  algos.push_back(std::make_unique<Sac>(kIn, kAct, sac, 1));
  sac.quantiles = 25;  // TQC critics
  algos.push_back(std::make_unique<Tqc>(kIn, kAct, sac, 1));
  std::vector<float> out(kBatch * kAct);
  for (auto& algo : algos) {
    for (int i = 0; i < 2; ++i) {  // warm up both TD3 phases and both Act sizes
      algo->Update(batch);
      algo->Act(inputs.data(), 2, true, out.data());
      algo->Act(inputs.data(), 2, false, out.data());
    }
    const long before = g_mallocs.load();
    for (int i = 0; i < 5; ++i) {
      algo->Update(batch);
      algo->Act(inputs.data(), 2, true, out.data());
      algo->Act(inputs.data(), 2, false, out.data());
      (void)algo->stats();
    }
    EXPECT_EQ(g_mallocs.load() - before, 0) << algo->name();
  }
}

TEST(AlgorithmAllocationTest, PpoUpdateDoesNotAllocateAfterTheFirstRollout) {
  if (!BDRL_COUNT_MALLOC) GTEST_SKIP() << "AddressSanitizer owns malloc";
  constexpr int T = 10, N = 10;  // 100 rows: minibatches of 64 and 36
  PpoConfig config;
  config.num_epochs = 2;
  config.clip_range_vf = 0.2f;
  Ppo ppo(kIn, kAct, config, 1);
  Rollout r;
  r.num_steps = T;
  r.num_envs = N;
  r.inputs = Random(T * N * kIn, 1);
  r.actions.resize(T * N * kAct);
  r.log_probs.resize(T * N);
  r.values.resize(T * N);
  r.rewards = Random(T * N, 2);
  r.last_values = Random(N, 3);
  ppo.Act(r.inputs.data(), T * N, true, r.actions.data(), r.log_probs.data(), r.values.data());
  std::vector<float> a(N * kAct), lp(N), v(N);
  ppo.Update(r);
  ppo.Act(r.inputs.data(), N, true, a.data(), lp.data(), v.data());
  const long before = g_mallocs.load();
  ppo.Update(r);
  ppo.Act(r.inputs.data(), N, true, a.data(), lp.data(), v.data());
  ppo.Evaluate(r.inputs.data(), a.data(), N, lp.data(), v.data());
  EXPECT_EQ(g_mallocs.load() - before, 0);
}

}  // namespace
}  // namespace bdrl::agent
