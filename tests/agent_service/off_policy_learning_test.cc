// DDPG, TD3, SAC and SAC with TQC critics, with HER (future_p 0.8, batch 128, one update per env
// step), solve the sparse 3-D point-mass reach task (threshold 0.05 m, 20 steps, 2 envs; a random
// or initial policy almost never succeeds) within at most 8000 env steps. Over seeds 1-8 they
// needed 1.2k-2.8k (TQC with 25 quantiles, 2 dropped: 2.0k-2.8k, median 2.4k; SAC 2.0k-2.8k).
#include <gtest/gtest.h>

#include <cstdio>

#include "agent_service/algorithms/ddpg.h"
#include "agent_service/algorithms/sac.h"
#include "agent_service/algorithms/td3.h"
#include "agent_service/algorithms/tqc.h"
#include "agent_service/point_mass_env.h"
#include "training_loop.h"

namespace bdrl::agent {
namespace {

using testing::OffPolicyLoop;

constexpr int kMaxEpisodeBatches = 200;  // 2 envs x 20 steps: at most 8000 env steps / updates
constexpr int kEvalEvery = 10;
const std::vector<int> kSmallNet = {64, 64};  // 3x256 learns as fast here but is 10x slower

// Trains until the deterministic policy succeeds on >= 95 % of 100 evaluation episodes (or the
// budget runs out), then checks >= 90 % on 200 other episodes.
void ExpectSolves(OffPolicyAlgorithm& algo, uint64_t seed) {
  PointMassConfig task;
  task.dim = 3;
  PointMassEnv env(task);
  OffPolicyLoop loop(env, algo, {128, 0.8, 1, seed});
  const auto start = std::chrono::steady_clock::now();
  int batches = 0;
  while (batches < kMaxEpisodeBatches) {
    loop.TrainEpisodes();
    ++batches;
    if (batches % kEvalEvery == 0 && loop.Evaluate(100, 0).success >= 0.95) break;
  }
  const testing::EvalResult eval = loop.Evaluate(200, 100000);
  std::printf("%s: %lld env steps / updates in %.1f s, eval success %.3f, return %.2f\n",
              algo.name().c_str(), static_cast<long long>(loop.env_steps()),
              testing::SecondsSince(start), eval.success, eval.mean_return);
  EXPECT_GE(eval.success, 0.9);
}

TEST(OffPolicyLearningTest, DdpgSolvesPointMass) {
  DdpgConfig config;
  config.hidden = kSmallNet;
  Ddpg algo(6, 3, config, 1);
  ExpectSolves(algo, 1);
}

TEST(OffPolicyLearningTest, Td3SolvesPointMass) {
  Td3Config config;
  config.hidden = kSmallNet;
  Td3 algo(6, 3, config, 2);
  ExpectSolves(algo, 2);
}

TEST(OffPolicyLearningTest, SacSolvesPointMass) {
  SacConfig config;
  config.hidden = kSmallNet;
  Sac algo(6, 3, config, 3);
  ExpectSolves(algo, 3);
}

TEST(OffPolicyLearningTest, TqcSolvesPointMass) {
  SacConfig config;
  config.hidden = kSmallNet;
  config.quantiles = 25;  // the zoo's TQC: 25 quantiles, 2 dropped per critic
  config.drop_per_net = 2;
  Tqc algo(6, 3, config, 3);
  ExpectSolves(algo, 3);
}

}  // namespace
}  // namespace bdrl::agent
