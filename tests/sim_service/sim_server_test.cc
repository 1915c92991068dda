// SimServer without LCM: replies equal the env library's, duplicates are answered from the
// cache without stepping, and every kind of bad input gets an error reply and a counter; a
// batch is handled command by command exactly like lone commands, and a malformed one not at all.
#include "sim_service/sim_server.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/clock.h"
#include "support/sim_commands.h"

namespace bdrl::sim {
namespace {

using bdrl::testing::BatchCommand;
using bdrl::testing::ResetCommand;
using bdrl::testing::StepCommand;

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
  // The replies of a batch (empty when it is rejected); utime zeroed so replies compare exactly.
  std::vector<sim_observation_t> SendBatch(const sim_batch_command_t& batch,
                                           bool* accepted = nullptr) {
    sim_batch_observation_t reply;
    const bool ok = server_.HandleBatch(batch, &reply, &states_, &num_states_);
    if (accepted) *accepted = ok;
    std::vector<sim_observation_t> replies(reply.observations.begin(),
                                           reply.observations.begin() + reply.num_observations);
    for (auto& r : replies) r.utime = 0;
    return replies;
  }
  SimServer server_;
  sim_state_t state_;
  bool has_state_ = false;
  std::vector<sim_state_t> states_;
  int num_states_ = 0;
};

std::vector<uint8_t> Bytes(sim_observation_t reply) {
  reply.utime = 0;  // the send time is the one field allowed to differ
  return bdrl::testing::Encode(reply);
}

TEST_F(SimServerTest, ServesItsIdRangeOnly) {
  EXPECT_FALSE(server_.Serves(9));
  EXPECT_TRUE(server_.Serves(10));
  EXPECT_TRUE(server_.Serves(11));
  EXPECT_FALSE(server_.Serves(12));
}

TEST_F(SimServerTest, RepliesMatchTheEnvLibraryBitForBit) {
  FetchEnv env(TaskId::kPush);
  env.Reset(77);
  auto reply = Send(ResetCommand(10, 0, 77));
  ASSERT_EQ(reply.status, sim_observation_t::STATUS_OK);
  EXPECT_EQ(reply.task, "FetchPush");
  EXPECT_EQ(reply.obs_dim, 25);
  EXPECT_EQ(reply.observation, env.observation());
  for (int t = 1; t <= kMaxEpisodeSteps; ++t) {
    const std::vector<double> action = {0.3, -0.2, std::sin(t * 0.3), 0.0};
    const StepResult expected = env.Step(action.data());
    reply = Send(StepCommand(10, t, action));
    ASSERT_EQ(reply.status, sim_observation_t::STATUS_OK) << reply.error;
    EXPECT_EQ(reply.step, t);
    EXPECT_EQ(reply.observation, env.observation());
    EXPECT_EQ(reply.reward, expected.reward);
    EXPECT_EQ(reply.truncated, t == kMaxEpisodeSteps);
  }
}

TEST_F(SimServerTest, RepeatedSeqIsAnsweredFromTheCacheWithoutStepping) {
  Send(ResetCommand(10, 0, 5));
  const auto first = Send(StepCommand(10, 1, {1, 0, 0, 0}));
  const int64_t steps = server_.total_steps();
  bool stepped = true;
  const auto again = Send(StepCommand(10, 1, {1, 0, 0, 0}), &stepped);
  EXPECT_FALSE(stepped);
  EXPECT_EQ(server_.total_steps(), steps);
  EXPECT_EQ(again.observation, first.observation);
  EXPECT_EQ(again.step, 1);
  EXPECT_EQ(server_.counters().Get("duplicates"), 1);
}

TEST_F(SimServerTest, StaleSeqIsRejected) {
  Send(ResetCommand(10, 5, 5));
  Send(StepCommand(10, 6, {0, 0, 0, 0}));
  const auto reply = Send(StepCommand(10, 3, {0, 0, 0, 0}));
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_STALE_SEQ);
  EXPECT_EQ(server_.counters().Get("stale_seq"), 1);
  EXPECT_EQ(server_.total_steps(), 1);
}

TEST_F(SimServerTest, BadActionsGetErrorRepliesAndNeverStep) {
  Send(ResetCommand(10, 0, 5));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  auto reply = Send(StepCommand(10, 1, {1, 0, 0}));
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_BAD_ACTION);
  EXPECT_NE(reply.error.find("action_dim"), std::string::npos);
  reply = Send(StepCommand(10, 2, {nan, 0, 0, 0}));
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_BAD_ACTION);
  reply = Send(StepCommand(10, 3, {0, inf, 0, 0}));
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_BAD_ACTION);
  // action_dim claims 4 but the array is shorter (a hand-built message).
  sim_command_t lying = StepCommand(10, 4, {0, 0});
  lying.action_dim = 4;
  reply = Send(lying);
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_BAD_ACTION);
  EXPECT_EQ(server_.counters().Get("bad_action"), 4);
  EXPECT_EQ(server_.total_steps(), 0);
  reply = Send(StepCommand(10, 5, {0, 0, 0, 0}));
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_OK);
  EXPECT_EQ(reply.step, 1);
}

TEST_F(SimServerTest, StepBeforeResetAndForeignRunAreRejected) {
  auto reply = Send(StepCommand(11, 0, {0, 0, 0, 0}));
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_NOT_RESET);
  Send(ResetCommand(11, 1, 5, "run-a"));
  reply = Send(StepCommand(11, 0, {0, 0, 0, 0}, "run-b"));
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_NOT_RESET);
  EXPECT_EQ(server_.counters().Get("not_reset"), 2);
}

TEST_F(SimServerTest, UnknownCommandIsRejected) {
  sim_command_t c = ResetCommand(10, 0, 1);
  c.command = 42;
  const auto reply = Send(c);
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_BAD_COMMAND);
  EXPECT_EQ(server_.counters().Get("bad_command"), 1);
}

TEST_F(SimServerTest, GraspedResetOfATaskWithBlockedFingersIsRejected) {
  sim_command_t c = ResetCommand(10, 0, 1);
  c.grasped = true;
  const auto reply = Send(c);
  EXPECT_EQ(reply.status, sim_observation_t::STATUS_BAD_COMMAND);
  EXPECT_NE(reply.error.find("FetchPush (env 10) cannot start grasped"), std::string::npos)
      << reply.error;
  EXPECT_EQ(server_.counters().Get("bad_command"), 1);
  // No episode began: a step is refused until a valid reset.
  EXPECT_EQ(Send(StepCommand(10, 1, {0, 0, 0, 0})).status, sim_observation_t::STATUS_NOT_RESET);
}

TEST(SimServerGraspTest, GraspedResetMatchesTheEnvLibraryBitForBit) {
  SimServerOptions options;
  options.task = TaskId::kPickAndPlace;
  options.num_envs = 1;
  SimServer server(options);
  FetchEnv env(TaskId::kPickAndPlace);
  env.Reset(9, true);
  sim_command_t c = ResetCommand(0, 0, 9);
  c.grasped = true;
  sim_observation_t reply;
  sim_state_t state;
  bool has_state = false;
  server.Handle(c, &reply, &state, &has_state);
  ASSERT_EQ(reply.status, sim_observation_t::STATUS_OK) << reply.error;
  EXPECT_EQ(reply.observation, env.observation());
  for (int i = 0; i < 3; ++i) EXPECT_EQ(reply.desired_goal[i], env.desired_goal()[i]);
}

TEST_F(SimServerTest, RecordedEpisodeStreamsEveryState) {
  sim_command_t reset = ResetCommand(11, 0, 3);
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
    Send(StepCommand(11, t, {0, 0, -1, 0}));
    ASSERT_TRUE(has_state_);
    EXPECT_EQ(state_.step, t);
    EXPECT_EQ(state_.last, t == kMaxEpisodeSteps);
  }
  sim_command_t annotated = ResetCommand(11, 99, 3);
  annotated.record = true;
  Send(annotated);
  sim_command_t step = StepCommand(11, 100, {0, 0, 0, 0});
  step.u_model = 0.5f;
  step.u_aleatoric = 0.25f;
  step.u_reward = 2.0f;
  Send(step);  // the video strip's uncertainties travel from the command to the state
  ASSERT_TRUE(has_state_);
  EXPECT_EQ(state_.u_model, 0.5f);
  EXPECT_EQ(state_.u_aleatoric, 0.25f);
  EXPECT_EQ(state_.u_reward, 2.0f);
  Send(ResetCommand(11, 101, 4));  // not recorded
  EXPECT_FALSE(has_state_);
}

TEST_F(SimServerTest, SameSeedSameEpisodeAcrossEnvs) {
  const auto a = Send(ResetCommand(10, 0, 1234));
  const auto b = Send(ResetCommand(11, 0, 1234));
  EXPECT_EQ(a.observation, b.observation);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(a.desired_goal[i], b.desired_goal[i]);
}

TEST_F(SimServerTest, BatchRepliesEqualLoneCommandRepliesBitForBit) {
  SimServer alone(Options());
  const auto handle_alone = [&alone](const sim_command_t& command) {
    sim_observation_t reply;
    sim_state_t state;
    bool has_state = false;
    alone.Handle(command, &reply, &state, &has_state);
    return reply;
  };
  for (int episode = 0; episode < 2; ++episode) {
    const int64_t seq0 = 100 * episode;
    const auto resets = SendBatch(
        BatchCommand({ResetCommand(10, seq0, 7 + episode), ResetCommand(11, seq0, 8 + episode)}));
    ASSERT_EQ(resets.size(), 2u);
    EXPECT_EQ(Bytes(resets[0]), Bytes(handle_alone(ResetCommand(10, seq0, 7 + episode))));
    EXPECT_EQ(Bytes(resets[1]), Bytes(handle_alone(ResetCommand(11, seq0, 8 + episode))));
    for (int t = 1; t <= kMaxEpisodeSteps; ++t) {
      const std::vector<double> a = {std::sin(0.3 * t), -0.4, std::cos(0.2 * t), 0.5};
      const std::vector<double> b = {-0.2, std::sin(0.5 * t), -0.7, -1.0};
      const auto replies =
          SendBatch(BatchCommand({StepCommand(10, seq0 + t, a), StepCommand(11, seq0 + t, b)}));
      ASSERT_EQ(replies.size(), 2u);
      ASSERT_EQ(replies[0].status, sim_observation_t::STATUS_OK) << replies[0].error;
      EXPECT_EQ(Bytes(replies[0]), Bytes(handle_alone(StepCommand(10, seq0 + t, a))));
      EXPECT_EQ(Bytes(replies[1]), Bytes(handle_alone(StepCommand(11, seq0 + t, b))));
    }
  }
  EXPECT_EQ(server_.total_steps(), alone.total_steps());
  EXPECT_EQ(server_.counters().Get("batches"), 2 * (kMaxEpisodeSteps + 1));
  EXPECT_EQ(server_.counters().Get("commands"), alone.counters().Get("commands"));
}

TEST_F(SimServerTest, RepeatedBatchIsAnsweredFromTheCacheWithoutStepping) {
  SendBatch(BatchCommand({ResetCommand(10, 0, 5), ResetCommand(11, 0, 6)}));
  const auto batch =
      BatchCommand({StepCommand(10, 1, {1, 0, 0, 0}), StepCommand(11, 1, {0, 1, 0, 0})});
  const auto first = SendBatch(batch);
  const int64_t steps = server_.total_steps();
  const int64_t commands = server_.counters().Get("commands");
  const auto again = SendBatch(batch);
  EXPECT_EQ(server_.total_steps(), steps);
  EXPECT_EQ(server_.counters().Get("commands"), commands);
  EXPECT_EQ(server_.counters().Get("duplicates"), 2);
  ASSERT_EQ(again.size(), 2u);
  EXPECT_EQ(Bytes(again[0]), Bytes(first[0]));
  EXPECT_EQ(Bytes(again[1]), Bytes(first[1]));
  EXPECT_EQ(again[1].step, 1);
}

TEST_F(SimServerTest, BadActionInABatchFailsOnlyItsEnv) {
  SendBatch(BatchCommand({ResetCommand(10, 0, 5), ResetCommand(11, 0, 6)}));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto replies = SendBatch(
      BatchCommand({StepCommand(10, 1, {nan, 0, 0, 0}), StepCommand(11, 1, {0.5, 0, 0, 0})}));
  ASSERT_EQ(replies.size(), 2u);
  EXPECT_EQ(replies[0].status, sim_observation_t::STATUS_BAD_ACTION);
  EXPECT_EQ(replies[0].env_id, 10);
  EXPECT_EQ(replies[1].status, sim_observation_t::STATUS_OK) << replies[1].error;
  EXPECT_EQ(replies[1].step, 1);
  EXPECT_EQ(server_.counters().Get("bad_action"), 1);
  EXPECT_EQ(server_.total_steps(), 1);
}

TEST_F(SimServerTest, BatchCommandsForOtherIdsAreLeftToTheirProcess) {
  const auto replies = SendBatch(BatchCommand({ResetCommand(3, 0, 1), ResetCommand(11, 0, 2),
                                               ResetCommand(12, 0, 3), ResetCommand(10, 0, 4)}));
  ASSERT_EQ(replies.size(), 2u);
  EXPECT_EQ(replies[0].env_id, 11);  // in the batch's order
  EXPECT_EQ(replies[1].env_id, 10);
  EXPECT_EQ(server_.counters().Get("foreign_env"), 2);
  EXPECT_EQ(server_.counters().Get("resets"), 2);
}

TEST_F(SimServerTest, BatchStreamsTheStatesOfRecordedEpisodesOnly) {
  sim_command_t recorded = ResetCommand(11, 0, 3);
  recorded.record = true;
  SendBatch(BatchCommand({ResetCommand(10, 0, 2), recorded}));
  ASSERT_EQ(num_states_, 1);
  EXPECT_EQ(states_[0].env_id, 11);
  EXPECT_EQ(states_[0].step, 0);
  SendBatch(BatchCommand({StepCommand(10, 1, {0, 0, 0, 0}), StepCommand(11, 1, {0, 0, 0, 0})}));
  ASSERT_EQ(num_states_, 1);
  EXPECT_EQ(states_[0].env_id, 11);
  EXPECT_EQ(states_[0].step, 1);
}

TEST_F(SimServerTest, MalformedBatchesAreCountedAndHandleNothing) {
  sim_batch_command_t short_array = BatchCommand({ResetCommand(10, 0, 1), ResetCommand(11, 0, 1)});
  short_array.num_commands = 3;  // claims more commands than it holds
  sim_batch_command_t empty = BatchCommand({});
  std::vector<sim_command_t> many;
  for (int i = 0; i <= kMaxBatchCommands; ++i) many.push_back(ResetCommand(10, i, 1));
  const sim_batch_command_t oversized = BatchCommand(many);
  const sim_batch_command_t mixed_runs =
      BatchCommand({ResetCommand(10, 0, 1), ResetCommand(11, 0, 1, "other-run")});
  for (const sim_batch_command_t& batch : {short_array, empty, oversized, mixed_runs}) {
    bool accepted = true;
    EXPECT_TRUE(SendBatch(batch, &accepted).empty());
    EXPECT_FALSE(accepted);
  }
  EXPECT_EQ(server_.counters().Get("bad_batch"), 4);
  EXPECT_EQ(server_.counters().Get("batches"), 0);
  EXPECT_EQ(server_.counters().Get("commands"), 0);
  EXPECT_EQ(server_.counters().Get("resets"), 0);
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

// A forged RESET of the run with seq INT64_MAX: before, it was accepted and every later command
// of the run's client was "older" (STATUS_STALE_SEQ) for good. Now it is answered with an
// error, counted as seq_jump, changes nothing, and the episode goes on.
TEST_F(SimServerTest, ForgedResetWithSeqFarAheadIsDroppedAndTheEpisodeGoesOn) {
  Send(ResetCommand(10, 5, 5));
  Send(StepCommand(10, 6, {1, 0, 0, 0}));
  const auto forged = Send(ResetCommand(10, std::numeric_limits<int64_t>::max(), 9));
  EXPECT_EQ(forged.status, sim_observation_t::STATUS_BAD_COMMAND);
  EXPECT_EQ(server_.counters().Get("seq_jump"), 1);
  EXPECT_EQ(server_.counters().Get("resets"), 1);
  const auto next = Send(StepCommand(10, 7, {1, 0, 0, 0}));
  EXPECT_EQ(next.status, sim_observation_t::STATUS_OK) << next.error;
  EXPECT_EQ(next.step, 2);  // the episode was not reset
  EXPECT_EQ(server_.counters().Get("stale_seq"), 0);
  // As the first command of an env, too.
  const auto first = Send(ResetCommand(11, std::numeric_limits<int64_t>::max(), 9));
  EXPECT_EQ(first.status, sim_observation_t::STATUS_BAD_COMMAND);
  EXPECT_EQ(Send(ResetCommand(11, 0, 5)).status, sim_observation_t::STATUS_OK);
  EXPECT_EQ(server_.counters().Get("seq_jump"), 2);
}

// Ahead by up to kSeqWindow of the newest seq is accepted, beyond it only when not ahead of the
// wall clock (a restarted client's seqs start at its wall clock in microseconds).
TEST_F(SimServerTest, SeqWindowIsBoundedAheadOfTheLastAcceptedAndOfTheClock) {
  const int64_t far = WallMicros() + kSeqClockSkewUs;  // the most the clock allows now
  EXPECT_EQ(Send(ResetCommand(10, far, 5)).status, sim_observation_t::STATUS_OK);
  EXPECT_EQ(Send(StepCommand(10, far + kSeqWindow, {0, 0, 0, 0})).status,
            sim_observation_t::STATUS_OK);
  const auto beyond = Send(StepCommand(10, far + 2 * kSeqWindow + 1, {0, 0, 0, 0}));
  EXPECT_EQ(beyond.status, sim_observation_t::STATUS_BAD_COMMAND);
  EXPECT_EQ(server_.counters().Get("seq_jump"), 1);
  EXPECT_EQ(server_.total_steps(), 1);
  // A restarted client of the same run on another env: seqs jump from 0 to the clock.
  EXPECT_EQ(Send(ResetCommand(11, 0, 5)).status, sim_observation_t::STATUS_OK);
  EXPECT_EQ(Send(ResetCommand(11, WallMicros(), 5)).status, sim_observation_t::STATUS_OK);
}

}  // namespace
}  // namespace bdrl::sim
