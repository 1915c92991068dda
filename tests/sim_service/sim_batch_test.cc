// Batched commands in one process over memq://, through SimClient, SimEndpoint and SimServer:
// batched Reset and Step give the same observations, bit for bit, as lone commands; two servers
// of disjoint ids both answer one batch; a repeated batch is answered from the cache; large rounds
// go in several batches and replies, each under 64 KB; malformed batches on the wire are counted
// drops, and the service keeps serving.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/lcm_bus.h"
#include "sim_service/fetch_env.h"
#include "sim_service/sim_client.h"
#include "sim_service/sim_endpoint.h"
#include "sim_service/sim_server.h"
#include "support/sim_commands.h"

namespace bdrl::sim {
namespace {

using bdrl::testing::BatchCommand;
using bdrl::testing::Encode;
using bdrl::testing::ResetCommand;
using bdrl::testing::StepCommand;

// One bdrl-sim in the test process: its logic and its LCM side on `bus`.
struct Service {
  Service(LcmBus& bus, TaskId task, int num_envs, int id_offset, const std::string& run_id = "")
      : server(Options(task, num_envs, id_offset, run_id)), endpoint(server, bus) {}
  static SimServerOptions Options(TaskId task, int num_envs, int id_offset,
                                  const std::string& run_id) {
    SimServerOptions options;
    options.task = task;
    options.num_envs = num_envs;
    options.id_offset = id_offset;
    options.run_id = run_id;
    return options;
  }
  int64_t Count(const std::string& name) const { return server.counters().Get(name); }
  SimServer server;
  SimEndpoint endpoint;
};

// Handles until nothing is left; a reply published by a handler is handled in the same pass.
void Drain(LcmBus& bus) {
  while (bus.Handle(20) > 0) {
  }
}

std::vector<double> Actions(int num_envs, int t) {
  std::vector<double> actions(static_cast<size_t>(num_envs * kActionDim));
  for (size_t k = 0; k < actions.size(); ++k) actions[k] = std::sin(0.37 * t + 1.3 * k);
  return actions;
}

// The reply's bytes without the fields that differ between two clients: send time and seq.
std::vector<uint8_t> Content(sim_observation_t reply) {
  reply.utime = 0;
  reply.seq = 0;
  return Encode(reply);
}

TEST(SimBatchTest, BatchedSteppingEqualsLoneCommandsBitForBit) {
  // memq:// is private to one bus, so each client has its own bus and service.
  LcmBus batched_bus("memq://");
  LcmBus lone_bus("memq://");
  Service batched_sim(batched_bus, TaskId::kPush, 4, 0);
  Service lone_sim(lone_bus, TaskId::kPush, 4, 0);
  SimClientOptions lone_options;
  lone_options.batch = false;
  SimClient batched(batched_bus, "run", {0, 1, 2, 3});
  SimClient lone(lone_bus, "run", {0, 1, 2, 3}, lone_options);
  for (int episode = 0; episode < 2; ++episode) {
    const std::vector<int64_t> seeds = {10 + episode, 20 + episode, 30 + episode, 10 + episode};
    batched.Reset(seeds);
    lone.Reset(seeds);
    for (int t = 0; t <= kMaxEpisodeSteps; ++t) {
      if (t > 0) {
        const std::vector<double> actions = Actions(4, t);
        batched.Step(actions.data());
        lone.Step(actions.data());
      }
      batched.CheckOk();
      for (int i = 0; i < 4; ++i) {
        ASSERT_EQ(Content(batched.observation(i)), Content(lone.observation(i)))
            << "episode " << episode << " step " << t << " env " << i;
      }
    }
  }
  EXPECT_TRUE(batched.observation(0).truncated);
  EXPECT_EQ(batched_sim.Count("batches"), 2 * (kMaxEpisodeSteps + 1));
  EXPECT_EQ(batched_sim.Count("commands"), lone_sim.Count("commands"));
  EXPECT_EQ(batched_sim.Count("steps"), 2 * kMaxEpisodeSteps * 4);
  EXPECT_EQ(lone_sim.Count("batches"), 0);
  EXPECT_EQ(batched.retransmits(), 0);
}

TEST(SimBatchTest, GraspedFlagsTravelPerEnvInABatch) {
  LcmBus bus("memq://");
  Service sim(bus, TaskId::kPickAndPlace, 3, 0);
  SimClient client(bus, "run", {0, 1, 2});
  client.Reset({4, 5, 6}, false, 0, {1, 0, 1});
  client.CheckOk();
  for (int i = 0; i < 3; ++i) {
    FetchEnv env(TaskId::kPickAndPlace);
    env.Reset(static_cast<uint64_t>(4 + i), i != 1);
    EXPECT_EQ(client.observation(i).observation, env.observation()) << "env " << i;
  }
  EXPECT_THROW(client.Reset({4, 5, 6}, false, 0, {1, 0}), std::invalid_argument);
}

TEST(SimBatchTest, TwoServersOfDisjointIdsBothAnswerOneBatch) {
  LcmBus bus("memq://");
  Service low(bus, TaskId::kReach, 2, 0);
  Service high(bus, TaskId::kReach, 2, 2);
  std::vector<sim_batch_observation_t> replies;
  bus.Subscribe<sim_batch_observation_t>(
      kSimObservationBatchChannel,
      [&](const std::string&, const sim_batch_observation_t& reply) { replies.push_back(reply); });
  SimClient client(bus, "run", {3, 0, 2, 1});
  client.Reset({1, 2, 3, 4});
  client.CheckOk();
  ASSERT_EQ(replies.size(), 2u);  // one batch, one reply from each server
  for (const auto& reply : replies) {
    ASSERT_EQ(reply.num_observations, 2);
    EXPECT_EQ(reply.observations[0].env_id / 2, reply.observations[1].env_id / 2);
  }
  for (const Service* sim : {&low, &high}) {
    EXPECT_EQ(sim->Count("batches"), 1);
    EXPECT_EQ(sim->Count("resets"), 2);
    EXPECT_EQ(sim->Count("foreign_env"), 2);
  }
  for (int i = 0; i < 4; ++i) EXPECT_EQ(client.observation(i).env_id, client.env_id(i));
  const std::vector<double> actions = Actions(4, 1);
  client.Step(actions.data());
  client.CheckOk();
  EXPECT_EQ(client.observation(2).step, 1);
}

// Two runs on one bus, each sim serving the same env ids but only its own run (--run-id): each
// client is answered by its own sim alone, batches and lone commands both, and the other sim
// counts the foreign run's messages without replying or stepping.
TEST(SimBatchTest, TwoRunsOnOneBusNeverStepEachOthersEnvs) {
  LcmBus bus("memq://");
  Service sim_a(bus, TaskId::kReach, 2, 0, "run-a");
  Service sim_b(bus, TaskId::kReach, 2, 0, "run-b");
  int replies_a = 0, replies_b = 0;
  bus.Subscribe<sim_batch_observation_t>(
      kSimObservationBatchChannel, [&](const std::string&, const sim_batch_observation_t& reply) {
        (reply.run_id == "run-a" ? replies_a : replies_b) += 1;
      });
  SimClient client_a(bus, "run-a", {0, 1});
  SimClient client_b(bus, "run-b", {0, 1});
  client_a.Reset({1, 2});
  client_a.CheckOk();
  client_b.Reset({3, 4});
  client_b.CheckOk();
  const std::vector<double> actions = Actions(2, 1);
  for (int t = 0; t < 3; ++t) {
    client_a.Step(actions.data());
    client_a.CheckOk();
  }
  client_b.Step(actions.data());
  client_b.CheckOk();
  EXPECT_EQ(client_a.observation(0).step, 3);
  EXPECT_EQ(client_b.observation(0).step, 1);
  EXPECT_EQ(sim_a.Count("steps"), 3 * 2);
  EXPECT_EQ(sim_b.Count("steps"), 1 * 2);
  EXPECT_EQ(sim_a.Count("foreign_run"), 2);  // run-b's reset and step batches
  EXPECT_EQ(sim_b.Count("foreign_run"), 4);
  EXPECT_EQ(replies_a, 4);  // one reply per batch: only its own sim answered
  EXPECT_EQ(replies_b, 2);
  // A lone command of another run gets no reply either.
  sim_observation_t lone_reply{};
  int lone = 0;
  bus.Subscribe<sim_observation_t>(kSimObservationChannel,
                                   [&](const std::string&, const sim_observation_t& r) {
                                     lone_reply = r;
                                     ++lone;
                                   });
  bus.Publish(kSimCommandChannel, bdrl::testing::ResetCommand(0, 99, 5, "run-c"));
  Drain(bus);
  EXPECT_EQ(lone, 0);
  EXPECT_EQ(sim_a.Count("foreign_run"), 3);
  EXPECT_EQ(sim_b.Count("foreign_run"), 5);
}

TEST(SimBatchTest, RepeatedBatchOnTheWireIsAnsweredFromTheCache) {
  LcmBus bus("memq://");
  Service sim(bus, TaskId::kPush, 2, 0);
  std::vector<sim_batch_observation_t> replies;
  bus.Subscribe<sim_batch_observation_t>(
      kSimObservationBatchChannel,
      [&](const std::string&, const sim_batch_observation_t& reply) { replies.push_back(reply); });
  bus.Publish(kSimCommandBatchChannel,
              BatchCommand({ResetCommand(0, 1, 5), ResetCommand(1, 1, 6)}));
  const auto step =
      BatchCommand({StepCommand(0, 2, {1, 0, 0, 0}), StepCommand(1, 2, {0, 0, 1, 0})});
  bus.Publish(kSimCommandBatchChannel, step);
  bus.Publish(kSimCommandBatchChannel, step);  // the client lost the reply and sends it again
  Drain(bus);
  ASSERT_EQ(replies.size(), 3u);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(Content(replies[2].observations[i]), Content(replies[1].observations[i]));
    EXPECT_EQ(replies[2].observations[i].seq, 2);
    EXPECT_EQ(replies[2].observations[i].step, 1);
  }
  EXPECT_EQ(sim.Count("steps"), 2);
  EXPECT_EQ(sim.Count("duplicates"), 2);
}

TEST(SimBatchTest, BadActionInABatchGetsTheOnlyErrorReply) {
  LcmBus bus("memq://");
  Service sim(bus, TaskId::kReach, 3, 0);
  SimClient client(bus, "run", {0, 1, 2});
  client.Reset({1, 2, 3});
  std::vector<double> actions = Actions(3, 1);
  actions[kActionDim] = std::numeric_limits<double>::infinity();  // env 1
  client.Step(actions.data());
  EXPECT_EQ(client.observation(0).status, sim_observation_t::STATUS_OK);
  EXPECT_EQ(client.observation(1).status, sim_observation_t::STATUS_BAD_ACTION);
  EXPECT_EQ(client.observation(2).status, sim_observation_t::STATUS_OK);
  EXPECT_EQ(client.observation(2).step, 1);
  EXPECT_EQ(sim.Count("bad_action"), 1);
  EXPECT_EQ(sim.Count("steps"), 2);
}

TEST(SimBatchTest, MalformedBatchesAreCountedDropsAndServingGoesOn) {
  LcmBus bus("memq://");
  Service sim(bus, TaskId::kReach, 2, 0);
  int replies = 0;
  bus.SubscribeRaw(kSimObservationBatchChannel,
                   [&](const std::string&, const void*, int) { ++replies; });
  const auto publish = [&](const std::vector<uint8_t>& bytes) {
    bus.PublishRaw(kSimCommandBatchChannel, bytes.data(), static_cast<int>(bytes.size()));
  };
  const std::string run = "run";
  const auto good = Encode(BatchCommand({ResetCommand(0, 1, 5), ResetCommand(1, 1, 6)}, run));
  const size_t count_offset = 8 + 8 + 4 + run.size() + 1;
  const auto with_count = [&](uint8_t high_byte, uint8_t low_byte) {
    auto bytes = good;
    bytes[count_offset] = high_byte;
    bytes[count_offset + 3] = low_byte;
    return bytes;
  };
  publish(std::vector<uint8_t>(100, 0xAB));                     // decode_error: not a batch at all
  publish(Encode(ResetCommand(0, 1, 5)));                       // decode_error: a lone command
  publish(with_count(0x7F, 0xFF));                              // bad_batch: 2^31 - 256 commands
  publish(with_count(0x00, 0x03));                              // bad_batch: 3 claimed, 2 present
  publish(with_count(0x00, 0x00));                              // bad_batch: empty
  publish(with_count(0xFF, 0xFF));                              // bad_batch: negative
  publish(std::vector<uint8_t>(good.begin(), good.end() - 1));  // bad_batch: truncated
  publish(Encode(BatchCommand({ResetCommand(0, 1, 5), ResetCommand(1, 1, 6, "other")}, run)));
  std::vector<uint8_t> huge(70 * 1024, 0);
  std::copy(good.begin(), good.end(), huge.begin());
  publish(huge);  // oversized
  Drain(bus);
  EXPECT_EQ(sim.Count("decode_error"), 2);
  EXPECT_EQ(sim.Count("bad_batch"), 6);
  EXPECT_EQ(sim.Count("oversized"), 1);
  EXPECT_EQ(sim.Count("commands"), 0);
  EXPECT_EQ(replies, 0);
  EXPECT_EQ(bus.handler_errors(), 0) << bus.last_handler_error();

  SimClient client(bus, run, {0, 1});
  client.Reset({5, 6});
  const std::vector<double> actions = Actions(2, 1);
  client.Step(actions.data());
  client.CheckOk();
  EXPECT_EQ(client.observation(1).step, 1);
  EXPECT_EQ(sim.Count("batches"), 2);
}

TEST(SimBatchTest, LargeRoundsGoInSeveralBatchesAndRepliesUnder64KB) {
  LcmBus bus("memq://");
  const int kEnvs = kMaxBatchCommands + 1;
  Service sim(bus, TaskId::kReach, kEnvs, 0);
  std::vector<int> sizes;
  bus.SubscribeRaw(kSimObservationBatchChannel,
                   [&](const std::string&, const void*, int size) { sizes.push_back(size); });
  std::vector<int> ids(static_cast<size_t>(kEnvs));
  for (int i = 0; i < kEnvs; ++i) ids[static_cast<size_t>(i)] = i;
  // A long run id: 64 commands would not fit in one message, and every error reply repeats it.
  const std::string run(2000, 'r');
  SimClient client(bus, run, ids);
  const std::vector<double> actions = Actions(kEnvs, 1);
  client.Step(actions.data());  // before any reset: every reply is an error naming the run
  for (int i = 0; i < kEnvs; ++i) {
    ASSERT_EQ(client.observation(i).status, sim_observation_t::STATUS_NOT_RESET) << i;
  }
  const int64_t batches = sim.Count("batches");
  EXPECT_GE(batches, 3);
  EXPECT_GT(static_cast<int64_t>(sizes.size()), batches);  // replies were split
  for (int size : sizes) EXPECT_LE(size, kMaxMessageBytes);
  EXPECT_EQ(sim.Count("oversized"), 0);
  std::vector<int64_t> seeds(ids.begin(), ids.end());
  client.Reset(seeds);
  client.Step(actions.data());
  client.CheckOk();
  for (int i = 0; i < kEnvs; ++i) EXPECT_EQ(client.observation(i).step, 1);
  EXPECT_EQ(client.retransmits(), 0);
}

}  // namespace
}  // namespace bdrl::sim
