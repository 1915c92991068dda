// Hindsight relabelling: goals come from ag_{t+1}..ag_T, rewards are recomputed from ag_{t+1},
// and relabelling with the next achieved goal gives reward 0.
#include "rl/replay_buffer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "rl/normalizer.h"

namespace bdrl::rl {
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

void ExpectSameBatch(const TransitionBatch& x, const TransitionBatch& y) {
  EXPECT_EQ(x.obs, y.obs);
  EXPECT_EQ(x.next_obs, y.next_obs);
  EXPECT_EQ(x.goal, y.goal);
  EXPECT_EQ(x.action, y.action);
  EXPECT_EQ(x.reward, y.reward);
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
  ExpectSameBatch(x, y);
}

// An episode whose object rests (ag constant) or, from step `lift`, rises 1 cm per step.
Episode ObjectEpisode(int id, int lift) {
  Episode e = LineEpisode(id);
  e.achieved.clear();
  for (int t = 0; t <= kT; ++t) {
    const float z = t > lift ? 0.01f * static_cast<float>(t - lift) : 0.0f;
    e.achieved.insert(e.achieved.end(), {0.5f, 0.5f, z});
  }
  return e;
}

TEST(ReplayBufferTest, TrajectoryEnergyCountsWorkDoneOnTheObject) {
  const Episode rest = ObjectEpisode(0, kT);
  EXPECT_EQ(TrajectoryEnergy(rest.achieved.data(), kT + 1, 3, 0.5, 0.04), 0.0);
  // Lift from step 2: steps 3..5 each rise 1 cm at 0.25 m/s. The first moving step gains
  // g 0.01 + 0.25^2 / 2, the next two g 0.01 each (speed constant): the sum of the increases.
  const Episode lifted = ObjectEpisode(0, 2);
  const double expected = 3 * 9.81 * 0.01 + 0.5 * 0.25 * 0.25;
  EXPECT_NEAR(TrajectoryEnergy(lifted.achieved.data(), kT + 1, 3, 0.5, 0.04), expected, 1e-5);
  // Per-step clip: the first step's gain (0.13) is cut to 0.05, the others (0.098) too.
  EXPECT_NEAR(TrajectoryEnergy(lifted.achieved.data(), kT + 1, 3, 0.05, 0.04), 0.15, 1e-6);
  // Falling gains nothing: reverse the lift.
  std::vector<float> fall(lifted.achieved.rbegin(), lifted.achieved.rend());
  for (size_t i = 0; i + 2 < fall.size(); i += 3) std::swap(fall[i], fall[i + 2]);  // xyz order
  EXPECT_EQ(TrajectoryEnergy(fall.data(), kT + 1, 3, 0.5, 0.04), 0.0);
}

TEST(ReplayBufferTest, EnergyPriorityDrawsEpisodesInProportionToTheirEnergy) {
  EpisodeReplayBuffer buffer(1000, kT, 2, 3, 4);
  buffer.set_energy_priority({1.0, 10.0, 0.04});
  buffer.Store(ObjectEpisode(0, kT));  // resting: energy 0, never drawn by energy
  buffer.Store(ObjectEpisode(1, 4));   // one step of lift
  buffer.Store(ObjectEpisode(2, 2));   // three steps
  const double e1 = buffer.episode_energy(1), e2 = buffer.episode_energy(2);
  ASSERT_GT(e1, 0.0);
  ASSERT_GT(e2, e1);
  std::mt19937_64 rng(5);
  TransitionBatch batch;
  const int n = 30000;
  buffer.Sample(n, 0.8, rng, &batch);
  int counts[3] = {0, 0, 0};
  for (int i = 0; i < n; ++i) ++counts[static_cast<int>(batch.obs[2 * i + 1]) - 100];
  EXPECT_EQ(counts[0], 0);
  EXPECT_NEAR(counts[2] / static_cast<double>(n), e2 / (e1 + e2), 0.01);

  // Half the draws by energy, half uniform: the resting episode gets a third of the uniform half.
  buffer.set_energy_priority({0.5, 10.0, 0.04});
  buffer.Sample(n, 0.8, rng, &batch);
  int rest = 0;
  for (int i = 0; i < n; ++i) rest += batch.obs[2 * i + 1] == 100.0f;
  EXPECT_NEAR(rest / static_cast<double>(n), 0.5 / 3.0, 0.01);

  // A new clip applies to the episodes already stored: three steps of 0.098-0.13 cut to 0.05.
  buffer.set_energy_priority({1.0, 0.05, 0.04});
  EXPECT_NEAR(buffer.episode_energy(2), 0.15, 1e-6);
  EXPECT_EQ(buffer.episode_energy(0), 0.0);

  // Evicting and clearing forget the energies.
  EpisodeReplayBuffer small(2 * kT, kT, 2, 3, 4);
  small.set_energy_priority({1.0, 10.0, 0.04});
  small.Store(ObjectEpisode(0, 2));
  small.Store(ObjectEpisode(1, kT));
  small.Store(ObjectEpisode(2, kT));    // evicts the only episode with energy
  small.Sample(200, 0.8, rng, &batch);  // falls back to uniform draws
  for (int i = 0; i < 200; ++i) EXPECT_NE(batch.obs[2 * i + 1], 100.0f);
  small.Clear();
  small.Store(ObjectEpisode(3, kT));
  small.Sample(50, 0.8, rng, &batch);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(batch.obs[2 * i + 1], 103.0f);
}

TEST(ReplayBufferTest, EnergyPriorityOffKeepsTheUniformStream) {
  EpisodeReplayBuffer plain(1000, kT, 2, 3, 4), off(1000, kT, 2, 3, 4);
  off.set_energy_priority({0.0, 0.5, 0.04});
  for (int id = 0; id < 4; ++id) {
    plain.Store(ObjectEpisode(id, id));
    off.Store(ObjectEpisode(id, id));
  }
  std::mt19937_64 a(11), b(11);
  TransitionBatch x, y;
  plain.Sample(256, 0.8, a, &x);
  off.Sample(256, 0.8, b, &y);
  ExpectSameBatch(x, y);
  EXPECT_EQ(a(), b());  // no extra random numbers drawn
  EXPECT_THROW(off.set_energy_priority({1.5, 0.5, 0.04}), std::invalid_argument);
  EXPECT_THROW(off.set_energy_priority({0.5, 0.0, 0.04}), std::invalid_argument);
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

// The exploration bonus: a sampled reward is min(0, r + scale b_t) with b_t of the drawn step;
// at scale 0 the batches are those of a buffer without bonuses, draw for draw.
TEST(ReplayBufferTest, BonusRaisesFailingRewardsOnlyAndScaleZeroChangesNothing) {
  EpisodeReplayBuffer plain(1000, kT, 2, 3, 4), bonus(1000, kT, 2, 3, 4);
  bonus.enable_bonus();
  EXPECT_TRUE(bonus.has_bonus());
  for (int id = 0; id < 3; ++id) {
    Episode e = LineEpisode(id);
    plain.Store(e);
    for (int t = 0; t < kT; ++t) e.bonus.push_back(0.1f * static_cast<float>(t + id));
    bonus.Store(e);
  }
  std::mt19937_64 rng_a(5), rng_b(5);
  TransitionBatch a, b;
  plain.Sample(256, 0.8, rng_a, &a);
  bonus.Sample(256, 0.8, rng_b, &b);
  ExpectSameBatch(a, b);  // scale 0
  bonus.set_bonus_scale(0.5f);
  std::mt19937_64 rng_c(5), rng_d(5);
  plain.Sample(256, 0.8, rng_c, &a);
  bonus.Sample(256, 0.8, rng_d, &b);
  EXPECT_EQ(a.obs, b.obs);  // the same draws
  int raised = 0;
  for (int i = 0; i < 256; ++i) {
    const float t = a.obs[static_cast<size_t>(2 * i)];
    const float id = a.obs[static_cast<size_t>(2 * i + 1)] - 100.0f;
    const float bt = 0.1f * (t + id);
    if (a.reward[static_cast<size_t>(i)] == 0.0f) {
      EXPECT_EQ(b.reward[static_cast<size_t>(i)], 0.0f);  // a success stays 0
    } else {
      EXPECT_FLOAT_EQ(b.reward[static_cast<size_t>(i)], -1.0f + 0.5f * bt);
      raised += bt > 0.0f;
    }
  }
  EXPECT_GT(raised, 50);
  // Kept with the episode, clamped to [0, 1]; episodes stored without get zeros.
  Episode odd = LineEpisode(9);
  odd.bonus = {2.0f, -1.0f, std::nanf(""), 0.5f, 0.25f};
  bonus.Store(odd);
  bonus.Store(LineEpisode(10));
  EXPECT_EQ(bonus.GetEpisode(3).bonus, (std::vector<float>{1.0f, 0.0f, 0.0f, 0.5f, 0.25f}));
  EXPECT_EQ(bonus.GetEpisode(4).bonus, std::vector<float>(kT, 0.0f));
  EXPECT_TRUE(plain.GetEpisode(0).bonus.empty());
  Episode wrong = LineEpisode(11);
  wrong.bonus = {0.5f};
  EXPECT_THROW(bonus.Store(wrong), std::invalid_argument);
  EXPECT_THROW(bonus.enable_bonus(), std::logic_error);  // only before the first Store
}

TEST(ReplayBufferTest, DropNewestForgetsTheLatestEpisodesOnly) {
  EpisodeReplayBuffer buffer(4 * kT, kT, 2, 3, 4);               // room for 4 episodes
  for (int id = 0; id < 6; ++id) buffer.Store(LineEpisode(id));  // 2-5 kept
  buffer.DropNewest(2);
  ASSERT_EQ(buffer.num_episodes(), 2);
  EXPECT_EQ(buffer.GetEpisode(0).obs[1], 102.0f);
  EXPECT_EQ(buffer.GetEpisode(1).obs[1], 103.0f);
  buffer.Store(LineEpisode(7));  // stored where episode 4 was
  EXPECT_EQ(buffer.GetEpisode(2).obs[1], 107.0f);
  std::mt19937_64 rng(1);
  TransitionBatch batch;
  buffer.Sample(512, 0.0, rng, &batch);
  std::set<float> ids;
  for (int i = 0; i < 512; ++i) ids.insert(batch.obs[static_cast<size_t>(2 * i + 1)]);
  EXPECT_EQ(ids, (std::set<float>{102.0f, 103.0f, 107.0f}));
  buffer.DropNewest(10);
  EXPECT_EQ(buffer.num_episodes(), 0);
}

}  // namespace
}  // namespace bdrl::rl
