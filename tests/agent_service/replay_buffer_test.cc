// Hindsight relabelling: goals come from ag_{t+1}..ag_T, rewards are recomputed from ag_{t+1},
// and relabelling with the next achieved goal gives reward 0 (rl-references pitfall 1).
#include "agent_service/replay_buffer.h"

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "agent_service/normalizer.h"

namespace bdrl::agent {
namespace {

constexpr int kT = 5;

// An episode on a line: ag_t = (t, 0, 0) metres, obs_t = (t, 100 + episode), goal far away.
Episode LineEpisode(int id) {
  Episode e;
  e.num_steps = kT;
  for (int t = 0; t <= kT; ++t) {
    e.obs.insert(e.obs.end(), {static_cast<float>(t), 100.0f + static_cast<float>(id)});
    e.achieved.insert(e.achieved.end(), {static_cast<float>(t), 0.0f, 0.0f});
  }
  e.goal = {1000.0f, 0.0f, 0.0f};
  for (int t = 0; t < kT; ++t) e.action.insert(e.action.end(), {static_cast<float>(t), 0, 0, 0});
  return e;
}

TEST(ReplayBufferTest, FutureIndexCoversNextToLast) {
  for (int t = 0; t < kT; ++t) {
    EXPECT_EQ(EpisodeReplayBuffer::FutureIndex(t, kT, 0.0), t + 1);
    EXPECT_EQ(EpisodeReplayBuffer::FutureIndex(t, kT, 0.999999), kT);
  }
}

TEST(ReplayBufferTest, RelabelledGoalsComeFromTheNextAchievedGoalOnwards) {
  EpisodeReplayBuffer buffer(1000, kT, 2, 3, 4);
  buffer.Store(LineEpisode(0));
  std::mt19937_64 rng(1);
  TransitionBatch batch;
  std::map<int, std::set<int>> goals_for_t;
  for (int rep = 0; rep < 200; ++rep) {
    buffer.Sample(64, 1.0, rng, &batch);
    for (int i = 0; i < batch.size; ++i) {
      const int t = static_cast<int>(batch.obs[static_cast<size_t>(2 * i)]);
      EXPECT_EQ(batch.next_obs[static_cast<size_t>(2 * i)], static_cast<float>(t + 1));
      EXPECT_EQ(batch.action[static_cast<size_t>(4 * i)], static_cast<float>(t));
      const int g = static_cast<int>(batch.goal[static_cast<size_t>(3 * i)]);
      goals_for_t[t].insert(g);
      // ag_{t+1} = t + 1: the goal is reached (d < 0.05) only when g == t + 1.
      EXPECT_EQ(batch.reward[static_cast<size_t>(i)], g == t + 1 ? 0.0f : -1.0f);
    }
  }
  for (int t = 0; t < kT; ++t) {
    std::set<int> expected;
    for (int j = t + 1; j <= kT; ++j) expected.insert(j);
    EXPECT_EQ(goals_for_t[t], expected) << "t = " << t;
  }
}

TEST(ReplayBufferTest, HerOffKeepsTheEpisodeGoalAndRelabelRatioMatches) {
  EpisodeReplayBuffer buffer(1000, kT, 2, 3, 4);
  buffer.Store(LineEpisode(0));
  std::mt19937_64 rng(2);
  TransitionBatch batch;
  buffer.Sample(256, 0.0, rng, &batch);
  for (int i = 0; i < batch.size; ++i) {
    EXPECT_EQ(batch.goal[static_cast<size_t>(3 * i)], 1000.0f);
    EXPECT_EQ(batch.reward[static_cast<size_t>(i)], -1.0f);
  }
  int relabelled = 0;
  const int n = 20000;
  buffer.Sample(n, 0.8, rng, &batch);
  for (int i = 0; i < n; ++i) relabelled += batch.goal[static_cast<size_t>(3 * i)] != 1000.0f;
  EXPECT_NEAR(relabelled / static_cast<double>(n), 0.8, 0.015);
}

TEST(ReplayBufferTest, EvictsOldestEpisodesAtCapacity) {
  EpisodeReplayBuffer buffer(3 * kT, kT, 2, 3, 4);
  for (int id = 0; id < 5; ++id) buffer.Store(LineEpisode(id));
  EXPECT_EQ(buffer.num_episodes(), 3);
  EXPECT_EQ(buffer.GetEpisode(0).obs[1], 102.0f);
  EXPECT_EQ(buffer.GetEpisode(2).obs[1], 104.0f);
  std::mt19937_64 rng(3);
  TransitionBatch batch;
  buffer.Sample(300, 0.5, rng, &batch);
  for (int i = 0; i < batch.size; ++i) EXPECT_GE(batch.obs[static_cast<size_t>(2 * i + 1)], 102.0f);
}

TEST(ReplayBufferTest, WrongSizesAreRejected) {
  EpisodeReplayBuffer buffer(1000, kT, 2, 3, 4);
  Episode e = LineEpisode(0);
  e.action.pop_back();
  EXPECT_THROW(buffer.Store(e), std::invalid_argument);
  TransitionBatch batch;
  std::mt19937_64 rng(4);
  EXPECT_THROW(buffer.Sample(1, 0.8, rng, &batch), std::logic_error);
}

TEST(ReplayBufferTest, SameSeedSameBatch) {
  EpisodeReplayBuffer buffer(1000, kT, 2, 3, 4);
  for (int id = 0; id < 4; ++id) buffer.Store(LineEpisode(id));
  std::mt19937_64 a(9), b(9);
  TransitionBatch x, y;
  buffer.Sample(128, 0.8, a, &x);
  buffer.Sample(128, 0.8, b, &y);
  EXPECT_EQ(x.obs, y.obs);
  EXPECT_EQ(x.goal, y.goal);
  EXPECT_EQ(x.reward, y.reward);
}

TEST(NormalizerTest, MatchesMeanStdWithFloorAndClips) {
  ObservationNormalizer norm(2, 0.01, 5.0, 200.0);
  const std::vector<float> rows = {1, 7, 3, 7, 5, 7};
  norm.Update(rows.data(), 3);
  norm.Recompute();
  EXPECT_NEAR(norm.mean()[0], 3.0, 1e-12);
  EXPECT_NEAR(norm.std()[0], std::sqrt(8.0 / 3.0), 1e-12);
  EXPECT_NEAR(norm.std()[1], 0.01, 1e-12);  // constant input: the std floor eps
  const std::vector<float> x = {3, 8, 1e6f, 7};
  std::vector<float> out(4);
  norm.Normalize(x.data(), 2, out.data());
  EXPECT_FLOAT_EQ(out[0], 0.0f);
  EXPECT_FLOAT_EQ(out[1], 5.0f);  // (8 - 7) / 0.01 = 100, clipped to 5
  EXPECT_FLOAT_EQ(out[2], 5.0f);  // raw clip to 200 first, then clip to 5
  ObservationNormalizer copy(2);
  copy.SetState(norm.State());
  EXPECT_EQ(copy.mean(), norm.mean());
  EXPECT_THROW(copy.SetState({1.0}), std::invalid_argument);
}

}  // namespace
}  // namespace bdrl::agent
