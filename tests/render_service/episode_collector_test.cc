// EpisodeCollector: whole episodes from SIM_STATE messages, per (run id, env id); incomplete
// and invalid input counted, never returned.
#include "render_service/episode_collector.h"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <string>
#include <vector>

namespace bdrl::sim {
namespace {

constexpr int kNq = 22;

sim_state_t State(const std::string& run, int env, int64_t episode, int step) {
  sim_state_t s{};
  s.utime = 0;
  s.run_id = run;
  s.env_id = env;
  s.episode = episode;
  s.seed = 100 + episode;
  s.task = "FetchPush";
  s.step = step;
  s.last = step == kMaxEpisodeSteps;
  s.sim_time = 0.04 * step;
  s.nq = kNq;
  s.qpos.assign(kNq, 0.01 * step);
  s.desired_goal[0] = 1.3;
  s.desired_goal[1] = 0.75;
  s.desired_goal[2] = 0.42;
  s.reward = step == 0 ? 0.0 : -1.0;
  s.success = false;
  return s;
}

// Feeds steps [from, to] and returns what the last one produced.
std::optional<RecordedEpisode> Feed(EpisodeCollector& c, const std::string& run, int env,
                                    int64_t episode, int from, int to, int skip = -1) {
  std::optional<RecordedEpisode> out;
  for (int step = from; step <= to; ++step) {
    if (step == skip) continue;
    out = c.Add(State(run, env, episode, step));
    if (step < to) {
      EXPECT_FALSE(out.has_value()) << "step " << step;
    }
  }
  return out;
}

TEST(EpisodeCollectorTest, CompleteEpisodeIsReturnedOnItsLastState) {
  EpisodeCollector c;
  const auto e = Feed(c, "run", 3, 9, 0, kMaxEpisodeSteps);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->run_id, "run");
  EXPECT_EQ(e->env_id, 3);
  EXPECT_EQ(e->episode, 9);
  EXPECT_EQ(e->seed, 109);
  EXPECT_EQ(e->task, TaskId::kPush);
  ASSERT_EQ(e->frames.size(), static_cast<size_t>(kMaxEpisodeSteps + 1));
  EXPECT_EQ(e->frames[17].step, 17);
  EXPECT_DOUBLE_EQ(e->frames[17].qpos[0], 0.17);
  EXPECT_DOUBLE_EQ(e->frames[17].reward, -1.0);
  EXPECT_DOUBLE_EQ(e->frames[0].desired_goal[2], 0.42);
  EXPECT_EQ(c.incomplete_episodes(), 0);
  EXPECT_EQ(c.in_progress(), 0u);
}

TEST(EpisodeCollectorTest, MissingStepMakesTheEpisodeIncompleteOnce) {
  EpisodeCollector c;
  EXPECT_FALSE(Feed(c, "run", 0, 1, 0, kMaxEpisodeSteps, /*skip=*/20).has_value());
  EXPECT_EQ(c.incomplete_episodes(), 1);
  EXPECT_EQ(c.in_progress(), 0u);
  // The next episode on the same env is unaffected.
  EXPECT_TRUE(Feed(c, "run", 0, 2, 0, kMaxEpisodeSteps).has_value());
  EXPECT_EQ(c.incomplete_episodes(), 1);
}

TEST(EpisodeCollectorTest, JoiningMidEpisodeAndAbandonedEpisodesAreCounted) {
  EpisodeCollector c;
  EXPECT_FALSE(Feed(c, "run", 0, 1, 30, kMaxEpisodeSteps).has_value());  // started late
  EXPECT_EQ(c.incomplete_episodes(), 1);
  Feed(c, "run", 0, 2, 0, 10);  // never finished
  EXPECT_TRUE(Feed(c, "run", 0, 3, 0, kMaxEpisodeSteps).has_value());
  EXPECT_EQ(c.incomplete_episodes(), 2);
}

TEST(EpisodeCollectorTest, InterleavedEnvsAndRunsStaySeparate) {
  EpisodeCollector c;
  int complete = 0;
  for (int step = 0; step <= kMaxEpisodeSteps; ++step) {
    complete += c.Add(State("a", 0, 5, step)).has_value() ? 1 : 0;
    complete += c.Add(State("a", 1, 5, step)).has_value() ? 1 : 0;
    complete += c.Add(State("b", 0, 5, step)).has_value() ? 1 : 0;
  }
  EXPECT_EQ(complete, 3);
  EXPECT_EQ(c.incomplete_episodes(), 0);
}

TEST(EpisodeCollectorTest, InvalidStatesAreCountedAndBreakTheirEpisode) {
  EpisodeCollector c;
  sim_state_t unknown = State("run", 0, 1, 0);
  unknown.task = "FetchDance";
  EXPECT_FALSE(c.Add(unknown).has_value());
  sim_state_t nan = State("run", 0, 1, 0);
  nan.qpos[4] = std::nan("");
  EXPECT_FALSE(c.Add(nan).has_value());
  sim_state_t bad_nq = State("run", 0, 1, 0);
  bad_nq.nq = kNq + 1;
  EXPECT_FALSE(c.Add(bad_nq).has_value());
  sim_state_t bad_step = State("run", 0, 1, kMaxEpisodeSteps + 1);
  EXPECT_FALSE(c.Add(bad_step).has_value());
  EXPECT_EQ(c.bad_states(), 4);

  Feed(c, "run", 0, 2, 0, 5);
  sim_state_t inf = State("run", 0, 2, 6);
  inf.desired_goal[1] = INFINITY;
  EXPECT_FALSE(c.Add(inf).has_value());
  EXPECT_FALSE(Feed(c, "run", 0, 2, 7, kMaxEpisodeSteps).has_value());
  EXPECT_EQ(c.bad_states(), 5);
  EXPECT_EQ(c.incomplete_episodes(), 1);
}

}  // namespace
}  // namespace bdrl::sim
