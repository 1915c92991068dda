// SimServer without LCM: replies equal the env library's, duplicates are answered from the
// cache without stepping, and every kind of bad input gets an error reply and a counter.
#include "sim_service/sim_server.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace bdrl::sim {
namespace {

sim_command_t Reset(int env_id, int64_t seq, int64_t seed, const std::string& run = "run") {
  sim_command_t c;
  c.run_id = run;
  c.seq = seq;
  c.env_id = env_id;
  c.command = sim_command_t::COMMAND_RESET;
  c.seed = seed;
  c.record = false;
  c.action_dim = 0;
  return c;
}

sim_command_t Step(int env_id, int64_t seq, std::vector<double> action,
                   const std::string& run = "run") {
  sim_command_t c;
  c.run_id = run;
  c.seq = seq;
  c.env_id = env_id;
  c.command = sim_command_t::COMMAND_STEP;
  c.action_dim = static_cast<int32_t>(action.size());
  c.action = std::move(action);
  return c;
}

class SimServerTest : public ::testing::Test {
 protected:
  SimServerTest() : server_(Options()) {}
  static SimServerOptions Options() {
    SimServerOptions options;
    options.task = TaskId::kPush;
    options.num_envs = 2;
    options.id_offset = 10;
    return options;
  }
  sim_observation_t Send(const sim_command_t& command, bool* stepped = nullptr) {
    sim_observation_t reply;
    bool has_state = false;
    const bool fresh = server_.Handle(command, &reply, &state_, &has_state);
    if (stepped) *stepped = fresh;
    has_state_ = has_state;
    return reply;
  }
  SimServer server_;
  sim_state_t state_;
  bool has_state_ = false;
};

TEST_F(SimServerTest, ServesItsIdRangeOnly) {
  EXPECT_FALSE(server_.Serves(9));
  EXPECT_TRUE(server_.Serves(10));
  EXPECT_TRUE(server_.Serves(11));
  EXPECT_FALSE(server_.Serves(12));
}

TEST_F(SimServerTest, RepliesMatchTheEnvLibraryBitForBit) {
  FetchEnv env(TaskId::kPush);
  env.Reset(77);
  auto reply = Send(Reset(10, 0, 77));
  ASSERT_EQ(reply.status, sim_observation_t::STATUS_OK);
  EXPECT_EQ(reply.task, "FetchPush");
  EXPECT_EQ(reply.obs_dim, 25);
  EXPECT_EQ(reply.observation, env.observation());
  for (int t = 1; t <= kMaxEpisodeSteps; ++t) {
    const std::vector<double> action = {0.3, -0.2, std::sin(t * 0.3), 0.0};
    const StepResult expected = env.Step(action.data());
    reply = Send(Step(10, t, action));
    ASSERT_EQ(reply.status, sim_observation_t::STATUS_OK) << reply.error;
    EXPECT_EQ(reply.step, t);
    EXPECT_EQ(reply.observation, env.observation());
    EXPECT_EQ(reply.reward, expected.reward);
    EXPECT_EQ(reply.truncated, t == kMaxEpisodeSteps);
  }
}

TEST_F(SimServerTest, RepeatedSeqIsAnsweredFromTheCacheWithoutStepping) {
  Send(Reset(10, 0, 5));
  const auto first = Send(Step(10, 1, {1, 0, 0, 0}));
  const int64_t steps = server_.total_steps();
  bool stepped = true;
  const auto again = Send(Step(10, 1, {1, 0, 0, 0}), &stepped);
  EXPECT_FALSE(stepped);
  EXPECT_EQ(server_.total_steps(), steps);
  EXPECT_EQ(again.observation, first.observation);
  EXPECT_EQ(again.step, 1);
  EXPECT_EQ(server_.counters().Get("duplicates"), 1);
}

TEST_F(SimServerTest, StaleSeqIsRejected) {
  Send(Reset(10, 5, 5));
  Send(Step(10, 6, {0, 0, 0, 0}));
  const auto reply = Send(Step(10, 3, {0, 0, 0, 0}));
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_STALE_SEQ);
  EXPECT_EQ(server_.counters().Get("stale_seq"), 1);
  EXPECT_EQ(server_.total_steps(), 1);
}

TEST_F(SimServerTest, BadActionsGetErrorRepliesAndNeverStep) {
  Send(Reset(10, 0, 5));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  auto reply = Send(Step(10, 1, {1, 0, 0}));
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_BAD_ACTION);
  EXPECT_NE(reply.error.find("action_dim"), std::string::npos);
  reply = Send(Step(10, 2, {nan, 0, 0, 0}));
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_BAD_ACTION);
  reply = Send(Step(10, 3, {0, inf, 0, 0}));
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_BAD_ACTION);
  // action_dim claims 4 but the array is shorter (a hand-built message).
  sim_command_t lying = Step(10, 4, {0, 0});
  lying.action_dim = 4;
  reply = Send(lying);
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_BAD_ACTION);
  EXPECT_EQ(server_.counters().Get("bad_action"), 4);
  EXPECT_EQ(server_.total_steps(), 0);
  reply = Send(Step(10, 5, {0, 0, 0, 0}));
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_OK);
  EXPECT_EQ(reply.step, 1);
}

TEST_F(SimServerTest, StepBeforeResetAndForeignRunAreRejected) {
  auto reply = Send(Step(11, 0, {0, 0, 0, 0}));
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_NOT_RESET);
  Send(Reset(11, 1, 5, "run-a"));
  reply = Send(Step(11, 0, {0, 0, 0, 0}, "run-b"));
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_NOT_RESET);
  EXPECT_EQ(server_.counters().Get("not_reset"), 2);
}

TEST_F(SimServerTest, UnknownCommandIsRejected) {
  sim_command_t c = Reset(10, 0, 1);
  c.command = 42;
  const auto reply = Send(c);
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_BAD_COMMAND);
  EXPECT_EQ(server_.counters().Get("bad_command"), 1);
}

TEST_F(SimServerTest, RecordedEpisodeStreamsEveryState) {
  sim_command_t reset = Reset(11, 0, 3);
  reset.record = true;
  reset.episode = 9;
  Send(reset);
  ASSERT_TRUE(has_state_);
  EXPECT_EQ(state_.step, 0);
  EXPECT_EQ(state_.env_id, 11);
  EXPECT_EQ(state_.episode, 9);
  EXPECT_GT(state_.nq, 0);
  EXPECT_EQ(static_cast<int>(state_.qpos.size()), state_.nq);
  for (int t = 1; t <= kMaxEpisodeSteps; ++t) {
    Send(Step(11, t, {0, 0, -1, 0}));
    ASSERT_TRUE(has_state_);
    EXPECT_EQ(state_.step, t);
    EXPECT_EQ(state_.last, t == kMaxEpisodeSteps);
  }
  sim_command_t annotated = Reset(11, 99, 3);
  annotated.record = true;
  Send(annotated);
  sim_command_t step = Step(11, 100, {0, 0, 0, 0});
  step.u_model = 0.5f;
  step.u_aleatoric = 0.25f;
  step.u_reward = 2.0f;
  Send(step);  // the video strip's uncertainties travel from the command to the state
  ASSERT_TRUE(has_state_);
  EXPECT_EQ(state_.u_model, 0.5f);
  EXPECT_EQ(state_.u_aleatoric, 0.25f);
  EXPECT_EQ(state_.u_reward, 2.0f);
  Send(Reset(11, 101, 4));  // not recorded
  EXPECT_FALSE(has_state_);
}

TEST_F(SimServerTest, SameSeedSameEpisodeAcrossEnvs) {
  const auto a = Send(Reset(10, 0, 1234));
  const auto b = Send(Reset(11, 0, 1234));
  EXPECT_EQ(a.observation, b.observation);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(a.desired_goal[i], b.desired_goal[i]);
}

TEST(SimServerOptionsTest, BadOptionsThrowNamingTheFlag) {
  SimServerOptions options;
  options.num_envs = 0;
  try {
    SimServer server(options);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--envs"), std::string::npos);
  }
}

}  // namespace
}  // namespace bdrl::sim
