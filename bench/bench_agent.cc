// The agent's own off-policy updates (agent::Sac and agent::Tqc, as bdrl-agent trains), on one
// thread:
//   BM_AgentUpdate/sac  items_per_second = SAC updates/s (twin scalar critics, their minimum)
//   BM_AgentUpdate/tqc  the same with TQC's critics (sac.quantiles 25, sac.drop_per_net 2)
// Networks and batch as the Fetch configuration: obs 28 (25 + 3 goal), action 4, 3 x 256 ReLU,
// batch 256. BM_SacUpdate (bdrl-bench-nn) is the same SAC update written on the nn primitives.
//   BM_ZooTqcUpdate     TQC at rl-baselines3-zoo's FetchPickAndPlace setting (3 x 512, batch
//                       2048, one update per env step): what that public budget costs here.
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

// Updates/s of one SAC or TQC agent on a fixed random batch of `rows` rows.
void RunUpdates(benchmark::State& state, const SacConfig& config, int rows) {
  Eigen::setNbThreads(1);
  const std::unique_ptr<OffPolicyAlgorithm> sac = MakeSacOrTqc(kInput, kAct, config, 1);
  nn::Rng rng(2);
  std::vector<float> inputs(rows * kInput), next(rows * kInput), actions(rows * kAct),
      rewards(rows);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (float& x : inputs) x = u(rng);
  for (float& x : next) x = u(rng);
  for (float& x : actions) x = u(rng);
  for (float& r : rewards) r = u(rng) < 0.0f ? -1.0f : 0.0f;
  const NormalizedBatch batch{rows, inputs.data(), next.data(), actions.data(), rewards.data()};
  sac->Update(batch);  // warm-up: workspaces reach their final sizes
  for (auto _ : state) sac->Update(batch);
  state.SetItemsProcessed(state.iterations());
}

void BM_AgentUpdate(benchmark::State& state) {
  SacConfig config;
  config.quantiles = static_cast<int>(state.range(0));
  RunUpdates(state, config, kBatch);
  state.SetLabel(config.quantiles > 0 ? "tqc" : "sac");
}
BENCHMARK(BM_AgentUpdate)->Arg(0)->Arg(25)->Unit(benchmark::kMillisecond)->MinTime(3.0);

void BM_ZooTqcUpdate(benchmark::State& state) {
  SacConfig config;
  config.hidden = {512, 512, 512};
  config.quantiles = 25;
  config.drop_per_net = 2;
  RunUpdates(state, config, 2048);
  state.SetLabel("tqc 3x512 batch 2048");
}
BENCHMARK(BM_ZooTqcUpdate)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace
}  // namespace bdrl::agent

BENCHMARK_MAIN();
