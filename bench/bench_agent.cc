// The agent's own off-policy updates (agent::Sac and agent::Tqc, as bdrl-agent trains), on one
// thread:
//   BM_AgentUpdate/sac  items_per_second = SAC updates/s (twin scalar critics, their minimum)
//   BM_AgentUpdate/tqc  the same with TQC's critics (sac.quantiles 25, sac.drop_per_net 2)
// Networks and batch as the Fetch configuration: obs 28 (25 + 3 goal), action 4, 3 x 256 ReLU,
// batch 256. BM_SacUpdate (bdrl-bench-nn) is the same SAC update written on the nn primitives.
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <memory>
#include <random>
#include <vector>

#include "agent_service/algorithms/tqc.h"
#include "common/nn/rng.h"

namespace bdrl::agent {
namespace {

constexpr int kInput = 28, kAct = 4, kBatch = 256;

void BM_AgentUpdate(benchmark::State& state) {
  Eigen::setNbThreads(1);
  SacConfig config;
  config.quantiles = static_cast<int>(state.range(0));
  const std::unique_ptr<OffPolicyAlgorithm> sac = MakeSacOrTqc(kInput, kAct, config, 1);
  nn::Rng rng(2);
  std::vector<float> inputs(kBatch * kInput), next(kBatch * kInput), actions(kBatch * kAct),
      rewards(kBatch);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (float& x : inputs) x = u(rng);
  for (float& x : next) x = u(rng);
  for (float& x : actions) x = u(rng);
  for (float& r : rewards) r = u(rng) < 0.0f ? -1.0f : 0.0f;
  const NormalizedBatch batch{kBatch, inputs.data(), next.data(), actions.data(), rewards.data()};
  sac->Update(batch);  // warm-up: workspaces reach their final sizes
  for (auto _ : state) sac->Update(batch);
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(config.quantiles > 0 ? "tqc" : "sac");
}
BENCHMARK(BM_AgentUpdate)->Arg(0)->Arg(25)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace
}  // namespace bdrl::agent

BENCHMARK_MAIN();
