// bdrl-sim as real processes over UDP multicast, inside a private network namespace
// (tests/netns_run.sh): two processes serve disjoint env ids (both answering one batch), replies
// equal the in-process env bit for bit, bad input and malformed batches are counted on the
// heartbeat, and a dead peer gives a clear error.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <set>

#include "bdrl/heartbeat_t.hpp"
#include "common/clock.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "sim_service/fetch_env.h"
#include "sim_service/sim_client.h"
#include "sim_service/sim_server.h"
#include "support/child_process.h"
#include "support/handle_until.h"
#include "support/sim_commands.h"

namespace bdrl::sim {
namespace {

const std::string kSim = BDRL_BINARY_DIR "/sim_service/bdrl-sim";

class SimNetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    BDRL_SKIP_WITHOUT_NETNS();
    bus_ = std::make_unique<LcmBus>();
    bus_->Subscribe<heartbeat_t>(kHeartbeatChannel,
                                 [this](const std::string&, const heartbeat_t& beat) {
                                   if (beat.service == "bdrl-sim") beats_[beat.pid] = beat;
                                 });
    sims_.push_back(std::make_unique<testing::ChildProcess>(
        std::vector<std::string>{kSim, "--task", "FetchPush", "--envs", "2", "--id-offset", "0"}));
    sims_.push_back(std::make_unique<testing::ChildProcess>(
        std::vector<std::string>{kSim, "--task", "FetchPush", "--envs", "2", "--id-offset", "2"}));
    ASSERT_TRUE(WaitFor([this] { return beats_.size() == 2; }, 20.0))
        << "no heartbeat from both bdrl-sim processes";
  }

  template <typename Predicate>
  bool WaitFor(Predicate done, double timeout_s) {
    return testing::HandleUntil(*bus_, done, timeout_s);
  }

  int64_t CounterOf(pid_t pid, const std::string& name) {
    const auto it = beats_.find(pid);
    if (it == beats_.end()) return -1;
    for (size_t i = 0; i < it->second.counter_names.size(); ++i) {
      if (it->second.counter_names[i] == name) return it->second.counter_values[i];
    }
    return -1;
  }

  std::unique_ptr<LcmBus> bus_;
  std::map<int, heartbeat_t> beats_;
  std::vector<std::unique_ptr<testing::ChildProcess>> sims_;
};

TEST_F(SimNetnsTest, TwoProcessesServeDisjointIdsBitExact) {
  SimClient client(*bus_, "netns-run", {0, 1, 2, 3});
  std::vector<std::unique_ptr<FetchEnv>> local;
  std::vector<int64_t> seeds = {11, 12, 13, 11};
  for (int i = 0; i < 4; ++i) {
    local.push_back(std::make_unique<FetchEnv>(TaskId::kPush));
    local.back()->Reset(static_cast<uint64_t>(seeds[static_cast<size_t>(i)]));
  }
  client.Reset(seeds);
  client.CheckOk();
  std::vector<double> actions(16);
  for (int t = 0; t < kMaxEpisodeSteps; ++t) {
    // env 3 repeats env 0's actions (and seed): it must repeat its trajectory.
    for (int e = 0; e < 4; ++e) {
      for (int k = 0; k < 4; ++k) {
        actions[static_cast<size_t>(4 * e + k)] = std::sin(0.7 * t + 4 * (e % 3) + k);
      }
    }
    client.Step(actions.data());
    client.CheckOk();
    for (int i = 0; i < 4; ++i) {
      local[static_cast<size_t>(i)]->Step(&actions[static_cast<size_t>(4 * i)]);
      ASSERT_EQ(client.observation(i).observation, local[static_cast<size_t>(i)]->observation())
          << "env " << i << " step " << t;
    }
  }
  EXPECT_TRUE(client.observation(3).truncated);
  // Same seed on env 0 and env 3, served by different processes: the same trajectory.
  EXPECT_EQ(client.observation(0).observation, client.observation(3).observation);
}

TEST_F(SimNetnsTest, BadInputIsAnsweredOrCountedAndServiceKeepsServing) {
  SimClient client(*bus_, "netns-bad", {1});
  client.Reset({5});
  std::vector<sim_command_t> commands(1);
  commands[0].command = sim_command_t::COMMAND_STEP;
  commands[0].env_id = 1;
  commands[0].action_dim = 4;
  commands[0].action = {std::numeric_limits<double>::quiet_NaN(), 0, 0, 0};
  client.Exchange(commands);
  EXPECT_EQ(client.observation(0).status, sim_observation_t::STATUS_BAD_ACTION);

  const std::vector<uint8_t> garbage(100, 0xAB);
  bus_->PublishRaw(kSimCommandChannel, garbage.data(), static_cast<int>(garbage.size()));
  const std::vector<uint8_t> huge(70 * 1024, 0);
  bus_->PublishRaw(kSimCommandChannel, huge.data(), static_cast<int>(huge.size()));
  const pid_t pid = sims_[0]->pid();
  EXPECT_TRUE(WaitFor(
      [&] { return CounterOf(pid, "decode_error") >= 1 && CounterOf(pid, "oversized") >= 1; }, 5.0))
      << "heartbeat did not count the malformed and the oversized message";
  EXPECT_GE(CounterOf(pid, "bad_action"), 1);

  const std::vector<double> action = {0.5, 0, 0, 0};
  client.Step(action.data());
  client.CheckOk();
  EXPECT_EQ(client.observation(0).step, 1);
  EXPECT_TRUE(sims_[0]->running());
}

TEST_F(SimNetnsTest, OneBatchIsAnsweredByBothProcesses) {
  const std::string run = "netns-batch";
  std::vector<sim_batch_observation_t> replies;
  const int id = bus_->Subscribe<sim_batch_observation_t>(
      kSimObservationBatchChannel, [&](const std::string&, const sim_batch_observation_t& reply) {
        if (reply.run_id == run) replies.push_back(reply);
      });
  std::vector<sim_command_t> resets;
  for (int env = 0; env < 4; ++env) resets.push_back(testing::ResetCommand(env, 1, 20 + env, run));
  bus_->Publish(kSimCommandBatchChannel, testing::BatchCommand(resets, run));
  EXPECT_TRUE(WaitFor([&] { return replies.size() >= 2; }, 5.0));
  bus_->Unsubscribe(id);
  ASSERT_EQ(replies.size(), 2u);
  std::set<int> ids;
  for (const auto& reply : replies) {
    ASSERT_EQ(reply.num_observations, 2);
    for (const auto& observation : reply.observations) {
      EXPECT_EQ(observation.status, sim_observation_t::STATUS_OK) << observation.error;
      ids.insert(observation.env_id);
    }
  }
  EXPECT_EQ(ids, (std::set<int>{0, 1, 2, 3}));
  // Each process handled the batch and left the other's two ids alone.
  for (const auto& sim : sims_) {
    const pid_t pid = sim->pid();
    EXPECT_TRUE(WaitFor(
        [&] { return CounterOf(pid, "batches") >= 1 && CounterOf(pid, "foreign_env") >= 2; }, 3.0))
        << "pid " << pid;
  }
}

TEST_F(SimNetnsTest, MalformedBatchesAreCountedAndServiceKeepsServing) {
  const std::string run = "netns-bad-batch";
  const auto good = testing::Encode(testing::BatchCommand(
      {testing::ResetCommand(0, 1, 5, run), testing::ResetCommand(1, 1, 6, run)}, run));
  auto huge_count = good;
  huge_count[8 + 8 + 4 + run.size() + 1] = 0x7F;  // num_commands about 2^31
  const auto mixed_runs = testing::Encode(testing::BatchCommand(
      {testing::ResetCommand(0, 1, 5, run), testing::ResetCommand(1, 1, 6, "other")}, run));
  const std::vector<uint8_t> garbage(100, 0xAB);
  std::vector<uint8_t> huge(70 * 1024, 0);
  std::copy(good.begin(), good.end(), huge.begin());
  for (const auto& bytes : {huge_count, mixed_runs, garbage, huge}) {
    bus_->PublishRaw(kSimCommandBatchChannel, bytes.data(), static_cast<int>(bytes.size()));
  }
  const pid_t pid = sims_[0]->pid();
  EXPECT_TRUE(WaitFor(
      [&] {
        return CounterOf(pid, "bad_batch") >= 2 && CounterOf(pid, "decode_error") >= 1 &&
               CounterOf(pid, "oversized") >= 1;
      },
      5.0))
      << "heartbeat did not count the malformed batches";
  EXPECT_EQ(CounterOf(pid, "resets"), 0);

  SimClient client(*bus_, run, {0, 1});
  client.Reset({5, 6});
  const std::vector<double> actions(8, 0.25);
  client.Step(actions.data());
  client.CheckOk();
  EXPECT_EQ(client.observation(1).step, 1);
  EXPECT_TRUE(sims_[0]->running());
}

TEST_F(SimNetnsTest, UnservedIdAndDeadPeerGiveAClearError) {
  SimClientOptions quick;
  quick.attempt_timeout_ms = 50;
  quick.max_attempts = 4;
  SimClient nobody(*bus_, "netns-none", {99}, quick);
  try {
    nobody.Reset({1});
    FAIL() << "expected SimTimeoutError";
  } catch (const SimTimeoutError& e) {
    EXPECT_EQ(e.env_id(), 99);
    EXPECT_NE(std::string(e.what()).find("env 99"), std::string::npos);
  }

  // The Reset must succeed: a budget (20 x 250 ms) no live sim misses, even on a loaded machine.
  SimClientOptions patient;
  patient.attempt_timeout_ms = 250;
  patient.max_attempts = 20;
  SimClient client(*bus_, "netns-dead", {0, 2}, patient);
  client.Reset({1, 2});
  sims_[1]->Stop(SIGKILL);
  const std::vector<double> actions(8, 0.0);
  try {
    client.Step(actions.data());
    FAIL() << "expected SimTimeoutError";
  } catch (const SimTimeoutError& e) {
    EXPECT_EQ(e.env_id(), 2);
  }
  EXPECT_GT(client.retransmits(), 0);
}

TEST_F(SimNetnsTest, SigtermStopsCleanlyWithAStoppedBeat) {
  const pid_t pid = sims_[0]->pid();
  const int status = sims_[0]->Stop(SIGTERM);
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_TRUE(WaitFor([&] { return beats_[pid].state == heartbeat_t::STATE_STOPPED; }, 2.0));
}

}  // namespace
}  // namespace bdrl::sim
