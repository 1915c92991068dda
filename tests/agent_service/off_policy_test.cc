// DDPG, TD3, SAC and SAC with TQC critics alike: Bellman targets clipped to [-1/(1-gamma), 0]
// (rewards are in [-1, 0]), the same seed gives bit-identical training, and the entries of State()
// restore an agent exactly.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cstdio>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "agent_service/algorithms/ddpg.h"
#include "agent_service/algorithms/sac.h"
#include "agent_service/algorithms/td3.h"
#include "agent_service/algorithms/tqc.h"
#include "agent_service/point_mass_env.h"
#include "common/nn/serialize.h"
#include "training_loop.h"

namespace bdrl::agent {
namespace {

constexpr int kIn = 4, kAct = 2;

// Builds a small agent of each kind: (clip_target, critic_lr, seed).
using Factory = std::function<std::unique_ptr<OffPolicyAlgorithm>(bool, float, uint64_t)>;

std::vector<Factory> Factories() {
  return {
      [](bool clip, float lr, uint64_t seed) -> std::unique_ptr<OffPolicyAlgorithm> {
        DdpgConfig c;
        c.hidden = {32, 32};
        c.clip_target = clip;
        c.critic_lr = lr;
        return std::make_unique<Ddpg>(kIn, kAct, c, seed);
      },
      [](bool clip, float lr, uint64_t seed) -> std::unique_ptr<OffPolicyAlgorithm> {
        Td3Config c;
        c.hidden = {32, 32};
        c.clip_target = clip;
        c.critic_lr = lr;
        return std::make_unique<Td3>(kIn, kAct, c, seed);
      },
      [](bool clip, float lr, uint64_t seed) -> std::unique_ptr<OffPolicyAlgorithm> {
        SacConfig c;
        c.hidden = {32, 32};
        c.clip_target = clip;
        c.critic_lr = lr;
        return std::make_unique<Sac>(kIn, kAct, c, seed);
      },
      [](bool clip, float lr, uint64_t seed) -> std::unique_ptr<OffPolicyAlgorithm> {
        SacConfig c;  // TQC critics
        c.hidden = {32, 32};
        c.clip_target = clip;
        c.critic_lr = lr;
        c.quantiles = 5;
        c.drop_per_net = 1;
        return std::make_unique<Tqc>(kIn, kAct, c, seed);
      },
  };
}

// A fixed batch of random inputs and actions with one constant reward.
struct Batch {
  Batch(int n, float reward) : inputs(n * kIn), next(n * kIn), actions(n * kAct), rewards(n) {
    nn::Rng rng(7);
    for (auto* v : {&inputs, &next, &actions}) {
      for (float& x : *v) x = nn::Uniform(rng, -1.0f, 1.0f);
    }
    std::fill(rewards.begin(), rewards.end(), reward);
  }
  NormalizedBatch view() const {
    return {static_cast<int>(rewards.size()), inputs.data(), next.data(), actions.data(),
            rewards.data()};
  }
  std::vector<float> inputs, next, actions, rewards;
};

double MeanQAfter(OffPolicyAlgorithm& algo, float reward, int updates) {
  const Batch batch(64, reward);
  for (int i = 0; i < updates; ++i) algo.Update(batch.view());
  return algo.stats().mean_q;
}

TEST(OffPolicyTest, TargetsAreClippedToTheReturnRange) {
  // gamma 0.98: returns lie in [-50, 0]. Reward +1 has the fixed point Q = 50 unclipped but
  // y = min(1 + gamma Q', 0) = 0 clipped; reward -100 gives y = -50 clipped, Q = -5000 not.
  for (const Factory& make : Factories()) {
    const std::string name = make(true, 1e-3f, 1)->name();
    EXPECT_NEAR(MeanQAfter(*make(true, 1e-3f, 1), 1.0f, 300), 0.0, 0.1) << name;
    EXPECT_GT(MeanQAfter(*make(false, 1e-3f, 1), 1.0f, 300), 1.5) << name;
    EXPECT_NEAR(MeanQAfter(*make(true, 1e-2f, 1), -100.0f, 1500), -50.0, 1.0) << name;
    EXPECT_LT(MeanQAfter(*make(false, 1e-2f, 1), -100.0f, 1500), -100.0) << name;
  }
}

// A checkpoint entry's values, comparable across dtypes (the int64 ones are small counts,
// exact as doubles).
std::vector<double> Values(const nn::NamedTensor& t) {
  if (t.tensor != nullptr) return {t.tensor->data(), t.tensor->data() + t.tensor->size()};
  return {static_cast<double>(*t.i64)};
}

// Actions taken while training on the point-mass task, and the final state.
struct TrainingRun {
  std::vector<float> actions;
  std::vector<std::vector<double>> state;
};

TrainingRun Train(const Factory& make, uint64_t seed) {
  auto algo = make(true, 1e-3f, seed);
  PointMassEnv env(PointMassConfig{});
  testing::OffPolicyLoop loop(env, *algo, {32, 0.8, 1, seed});
  for (int i = 0; i < 5; ++i) loop.TrainEpisodes();  // 200 env steps and updates
  TrainingRun run{loop.actions_taken(), {}};
  for (const nn::NamedTensor& t : algo->State()) run.state.push_back(Values(t));
  return run;
}

TEST(OffPolicyTest, SameSeedGivesBitIdenticalTraining) {
  for (const Factory& make : Factories()) {
    const std::string name = make(true, 1e-3f, 1)->name();
    const TrainingRun a = Train(make, 21), b = Train(make, 21), c = Train(make, 22);
    ASSERT_EQ(a.actions.size(), 200u * kAct) << name;
    EXPECT_EQ(a.actions, b.actions) << name;  // exact float equality
    EXPECT_NE(a.actions, c.actions) << name;
    ASSERT_EQ(a.state.size(), b.state.size());
    for (size_t i = 0; i < a.state.size(); ++i) EXPECT_EQ(a.state[i], b.state[i]) << name << i;
  }
}

TEST(OffPolicyTest, CheckpointRestoresTheAgent) {
  const std::string path =
      ::testing::TempDir() + "off_policy_state_" + std::to_string(::getpid()) + ".bdrlnn";
  for (const Factory& make : Factories()) {
    auto trained = make(true, 1e-3f, 1);
    const Batch batch(32, -1.0f);
    for (int i = 0; i < 7; ++i) trained->Update(batch.view());
    nn::SaveTensors(path, trained->State());
    auto restored = make(true, 1e-3f, 99);  // other initial weights
    nn::LoadTensors(path, restored->State());
    const std::string name = trained->name();
    EXPECT_EQ(restored->stats().updates, 7) << name;
    std::vector<float> a(8 * kAct), b(8 * kAct);
    trained->Act(batch.inputs.data(), 8, false, a.data());
    restored->Act(batch.inputs.data(), 8, false, b.data());
    EXPECT_EQ(a, b) << name;
    const auto sa = trained->State(), sb = restored->State();
    for (size_t i = 0; i < sa.size(); ++i) EXPECT_EQ(Values(sa[i]), Values(sb[i])) << sa[i].name;
  }
  std::remove(path.c_str());
}

// Whether any tensor whose name contains "target" changed across one update.
bool TargetsMoved(OffPolicyAlgorithm& algo, const NormalizedBatch& batch) {
  std::vector<std::vector<double>> before;
  for (const nn::NamedTensor& t : algo.State()) before.push_back(Values(t));
  algo.Update(batch);
  const auto after = algo.State();
  for (size_t i = 0; i < after.size(); ++i) {
    if (after[i].name.find("_target.") != std::string::npos && Values(after[i]) != before[i]) {
      return true;
    }
  }
  return false;
}

TEST(OffPolicyTest, TargetsMoveEveryTargetEveryUpdates) {
  // baselines' cycle: the polyak step follows every 40th update; here every 3rd.
  DdpgConfig dc;
  dc.hidden = {16};
  dc.target_every = 3;
  SacConfig sc;
  sc.hidden = {16};
  sc.target_every = 3;
  std::vector<std::unique_ptr<OffPolicyAlgorithm>> algos;
  algos.push_back(std::make_unique<Ddpg>(kIn, kAct, dc, 1));
  algos.push_back(std::make_unique<Sac>(kIn, kAct, sc, 1));
  const Batch batch(16, -1.0f);
  for (auto& algo : algos) {
    for (int update = 1; update <= 6; ++update) {
      EXPECT_EQ(TargetsMoved(*algo, batch.view()), update % 3 == 0) << algo->name() << update;
    }
  }
  dc.target_every = 0;
  EXPECT_THROW(Ddpg(kIn, kAct, dc, 1), std::invalid_argument);
  sc.target_every = 0;
  EXPECT_THROW(Sac(kIn, kAct, sc, 1), std::invalid_argument);
}

TEST(OffPolicyTest, QValuesArePureAndLeaveTrainingBitIdentical) {
  for (const Factory& make : Factories()) {
    auto probed = make(true, 1e-3f, 5), plain = make(true, 1e-3f, 5);
    const Batch batch(64, -1.0f);
    std::vector<float> q(64), again(64), few(8);
    for (int u = 0; u < 20; ++u) {
      probed->QValues(batch.inputs.data(), batch.actions.data(), 64, q.data());
      probed->QValues(batch.inputs.data(), batch.actions.data(), 64, again.data());
      EXPECT_EQ(q, again) << probed->name();
      probed->QValues(batch.inputs.data(), batch.actions.data(), 8, few.data());
      for (int i = 0; i < 8; ++i) EXPECT_NEAR(few[i], q[i], 1e-5f) << probed->name();
      probed->Update(batch.view());
      plain->Update(batch.view());
    }
    std::vector<float> a(64 * kAct), b(64 * kAct);
    probed->Act(batch.inputs.data(), 64, true, a.data());
    plain->Act(batch.inputs.data(), 64, true, b.data());
    EXPECT_EQ(a, b) << probed->name();  // no draw, no state change
    EXPECT_EQ(probed->stats().critic_loss, plain->stats().critic_loss) << probed->name();
  }
}

TEST(OffPolicyTest, ExplorationStaysInTheActionBox) {
  for (const Factory& make : Factories()) {
    auto algo = make(true, 1e-3f, 3);
    const Batch batch(256, -1.0f);
    std::vector<float> a(256 * kAct), b(256 * kAct);
    algo->Act(batch.inputs.data(), 256, true, a.data());
    algo->Act(batch.inputs.data(), 256, false, b.data());
    for (float x : a) {
      EXPECT_GE(x, -1.0f);
      EXPECT_LE(x, 1.0f);
    }
    EXPECT_NE(a, b) << algo->name();
  }
}

}  // namespace
}  // namespace bdrl::agent
