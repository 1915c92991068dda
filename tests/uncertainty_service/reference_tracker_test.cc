// ReferenceTracker: which states it keeps, Eq. 8 over them, and its checkpoint round trip.
#include "uncertainty_service/reference_tracker.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "tests/uncertainty_service/synthetic_episodes.h"

namespace bdrl::uncertainty {
namespace {

constexpr int kObs = 10, kGoal = 3, kAct = 4, kSteps = 10;

ReferenceTrackerConfig SmallConfig(int capacity, int stride) {
  ReferenceTrackerConfig c;
  c.obs_dim = kObs;
  c.goal_dim = kGoal;
  c.action_dim = kAct;
  c.capacity = capacity;
  c.stride = stride;
  c.mc_samples = 8;
  return c;
}

TEST(ReferenceTrackerTest, KeepsEveryStrideStepUpToCapacity) {
  std::mt19937_64 rng(1);
  const rl::Episode a = synthetic::RandomEpisode(kSteps, kObs, kAct, rng);
  const rl::Episode b = synthetic::RandomEpisode(kSteps, kObs, kAct, rng);
  ReferenceTracker tracker(SmallConfig(4, 4), 9);
  EXPECT_EQ(tracker.num_states(), 0);
  tracker.Keep(a);  // t = 0, 4, 8
  ASSERT_EQ(tracker.num_states(), 3);
  tracker.Keep(b);  // b's t = 0 only: the capacity is 4
  ASSERT_EQ(tracker.num_states(), 4);
  const int ts[4] = {0, 4, 8, 0};
  for (int i = 0; i < 4; ++i) {
    const rl::Episode& e = i < 3 ? a : b;
    const int t = ts[i];
    for (int j = 0; j < kObs; ++j) {
      EXPECT_EQ(tracker.obs()[static_cast<size_t>(i * kObs + j)],
                e.obs[static_cast<size_t>(t * kObs + j)]);
    }
    for (int j = 0; j < kGoal; ++j) {
      EXPECT_EQ(tracker.goal()[static_cast<size_t>(i * kGoal + j)], e.goal[static_cast<size_t>(j)]);
    }
    for (int j = 0; j < kAct; ++j) {
      const float prev = t == 0 ? 0.0f : e.action[static_cast<size_t>((t - 1) * kAct + j)];
      EXPECT_EQ(tracker.prev_action()[static_cast<size_t>(i * kAct + j)], prev) << i << " " << j;
    }
  }
  tracker.Keep(a);  // full: nothing more
  EXPECT_EQ(tracker.num_states(), 4);
  ReferenceTracker every_step(SmallConfig(100, 0), 9);  // stride < 1: every step
  every_step.Keep(a);
  EXPECT_EQ(every_step.num_states(), kSteps);
}

struct Model {
  BayesianNetworkConfig config;
  std::unique_ptr<BayesianNetwork> net;
  std::unique_ptr<BayesianTrainer> trainer;
  Model() {
    config.state_dim = kObs + kGoal;
    config.action_dim = kAct;
    config.hidden = {16, 16};
    config.return_hidden = 8;
    net = std::make_unique<BayesianNetwork>(config, 5);
    BayesianTrainerConfig t;
    t.max_steps = kSteps;
    t.batch_size = 8;
    t.buffer_transitions = 1000;
    trainer = std::make_unique<BayesianTrainer>(*net, kObs, kGoal, t, 6);
  }
};

TEST(ReferenceTrackerTest, ModelUncertaintyIsEq8MeanAndFollowsItsOwnStream) {
  Model m;
  std::mt19937_64 rng(2);
  const rl::Episode e = synthetic::RandomEpisode(kSteps, kObs, kAct, rng);
  m.trainer->AddEpisode(e);
  ReferenceTracker tracker(SmallConfig(8, 2), 21);
  EXPECT_EQ(tracker.ModelUncertainty(*m.net, *m.trainer), 0.0);  // no states yet
  tracker.Keep(e);
  ASSERT_EQ(tracker.num_states(), 5);
  // The same computation by hand: T = 8 masks per state from a stream seeded 21.
  const int n = 5, t = 8, in = m.net->input_dim();
  nn::Matrix x(n, in), rows(n * t, in), mean;
  m.trainer->NormalizeInputs(tracker.obs().data(), tracker.goal().data(),
                             tracker.prev_action().data(), n, x.data());
  for (int i = 0; i < n; ++i) rows.middleRows(i * t, t).rowwise() = x.row(i);
  nn::Rng stream(21);
  double expected[2] = {0.0, 0.0};
  for (double& value : expected) {
    m.net->ForwardPolicy(rows, stream);
    const nn::ConstMatrixMap a = m.net->action();
    for (int i = 0; i < n; ++i) value += ModelUncertainty(a.middleRows(i * t, t), &mean);
    value /= n;
  }
  const double first = tracker.ModelUncertainty(*m.net, *m.trainer);
  const double second = tracker.ModelUncertainty(*m.net, *m.trainer);
  EXPECT_GT(first, 0.0);
  EXPECT_EQ(first, expected[0]);
  EXPECT_EQ(second, expected[1]);  // the stream goes on: other masks
  EXPECT_NE(first, second);
}

TEST(ReferenceTrackerTest, CheckpointTensorsRestoreStatesAndStream) {
  Model m;
  std::mt19937_64 rng(3);
  const rl::Episode e = synthetic::RandomEpisode(kSteps, kObs, kAct, rng);
  m.trainer->AddEpisode(e);
  ReferenceTracker saved(SmallConfig(8, 3), 31);
  saved.Keep(e);
  saved.ModelUncertainty(*m.net, *m.trainer);  // advance the stream past its seed
  std::vector<nn::NamedTensor> out;
  saved.AppendCheckpointTensors(nullptr, &out);
  ASSERT_EQ(out.size(), 4u);
  // Through a real file: saved as the server saves it, loaded by its layout.
  const std::string path = ::testing::TempDir() + "/reference_tracker.bnn";
  nn::SaveTensors(path, out);
  const std::vector<nn::TensorInfo> layout = nn::ReadTensorInfo(path);

  ReferenceTracker loaded(SmallConfig(8, 3), 99);
  std::vector<nn::NamedTensor> in;
  loaded.AppendCheckpointTensors(&layout, &in);
  ASSERT_EQ(in.size(), out.size());
  for (size_t i = 0; i < in.size(); ++i) ASSERT_EQ(in[i].name, out[i].name);
  nn::LoadTensors(path, in);
  loaded.DecodeLoaded();
  loaded.ApplyLoaded();
  EXPECT_EQ(loaded.obs(), saved.obs());
  EXPECT_EQ(loaded.goal(), saved.goal());
  EXPECT_EQ(loaded.prev_action(), saved.prev_action());
  EXPECT_EQ(loaded.ModelUncertainty(*m.net, *m.trainer),
            saved.ModelUncertainty(*m.net, *m.trainer));
}

}  // namespace
}  // namespace bdrl::uncertainty
