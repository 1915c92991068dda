// End to end over LCM in a private network namespace: bdrl-sim and bdrl-agent as real
// processes. SAC + HER reaches >= 90 % deterministic success on FetchReach within 300
// episodes; the run folder holds the effective config and a checkpoint that --resume --eval
// loads; a sim that dies mid-run stops the agent with a clear error instead of a hang, and the
// checkpoint it writes then loads; a bad config key is named on stderr.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>

#include "bdrl/episode_data_t.hpp"
#include "bdrl/episode_summary_t.hpp"
#include "bdrl/evaluation_result_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "common/clock.h"
#include "common/lcm_bus.h"
#include "support/child_process.h"
#include "support/handle_until.h"

namespace bdrl {
namespace {

const std::string kSim = BDRL_BINARY_DIR "/sim_service/bdrl-sim";
const std::string kAgent = BDRL_BINARY_DIR "/agent_service/bdrl-agent";
const std::string kConfig = BDRL_SOURCE_DIR "/configs/sac_her_reach.yaml";

class AgentNetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    BDRL_SKIP_WITHOUT_NETNS();
    runs_ = ::testing::TempDir() + "/agent_netns_runs";
    std::filesystem::remove_all(runs_);
    bus_ = std::make_unique<LcmBus>();
    bus_->Subscribe<evaluation_result_t>(
        "AGENT_EVAL",
        [this](const std::string&, const evaluation_result_t& r) { evals_.push_back(r); });
    bus_->Subscribe<episode_summary_t>("AGENT_EPISODE",
                                       [this](const std::string&, const episode_summary_t& s) {
                                         if (!s.evaluation) ++episodes_;
                                       });
    bus_->Subscribe<episode_data_t>(
        "AGENT_EPISODE_DATA", [this](const std::string&, const episode_data_t& d) {
          if (d.num_steps == 50 && d.num_states == 51 && d.obs_dim == 10) ++data_;
        });
    bus_->Subscribe<training_stats_t>(
        "AGENT_TRAIN", [this](const std::string&, const training_stats_t& s) { stats_ = s; });
  }

  // Handles traffic until the child exits; returns its wait status (-1 on timeout).
  int RunUntilExit(testing::ChildProcess& child, double timeout_s) {
    const double deadline = MonotonicSeconds() + timeout_s;
    while (child.running()) {
      if (MonotonicSeconds() > deadline) return -1;
      bus_->Handle(50);
    }
    const int status = child.Stop();
    testing::HandleQueued(*bus_);  // what it sent last
    return status;
  }

  std::string runs_;
  std::unique_ptr<LcmBus> bus_;
  std::vector<evaluation_result_t> evals_;
  int episodes_ = 0, data_ = 0;
  training_stats_t stats_{};
};

TEST_F(AgentNetnsTest, SacHerSolvesReachOverLcmAndResumes) {
  testing::ChildProcess sim({kSim, "--task", "FetchReach", "--envs", "2"});
  testing::ChildProcess agent({kAgent, "--config", kConfig, "--episodes", "200", "--set",
                               "runs_dir=" + runs_, "--set", "run_name=reach", "--set",
                               "eval_every=50", "--set", "eval_episodes=20"});
  const int status = RunUntilExit(agent, 900.0);
  ASSERT_TRUE(WIFEXITED(status)) << "agent did not finish";
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(episodes_, 200);
  EXPECT_EQ(data_, 200);
  EXPECT_GT(stats_.updates, 0);
  ASSERT_FALSE(evals_.empty());
  double best = 0.0;
  for (const auto& r : evals_) best = std::max(best, r.success_rate);
  EXPECT_GE(best, 0.9) << "SAC+HER did not reach 90 % deterministic success on FetchReach";
  EXPECT_GE(evals_.back().success_rate, 0.9);
  EXPECT_TRUE(std::filesystem::exists(runs_ + "/reach/config.yaml"));
  EXPECT_TRUE(std::filesystem::exists(runs_ + "/reach/checkpoint.bnn"));

  evals_.clear();
  testing::ChildProcess eval({kAgent, "--resume", runs_ + "/reach", "--eval", "10"});
  const int eval_status = RunUntilExit(eval, 120.0);
  ASSERT_TRUE(WIFEXITED(eval_status));
  EXPECT_EQ(WEXITSTATUS(eval_status), 0);
  ASSERT_EQ(evals_.size(), 1u);
  EXPECT_GE(evals_[0].success_rate, 0.8) << "the resumed checkpoint lost the policy";
}

// The agent gives up on a sim after 20 attempts of 250 ms: 5 s that a live sim never leaves
// unanswered even on a loaded machine, and well inside the 30 s the agent has to stop.
TEST_F(AgentNetnsTest, DeadSimStopsTheAgentWithAnErrorNotAHang) {
  auto sim = std::make_unique<testing::ChildProcess>(
      std::vector<std::string>{kSim, "--task", "FetchReach", "--envs", "2"});
  testing::ChildProcess agent({kAgent, "--config", kConfig, "--episodes", "1000", "--set",
                               "runs_dir=" + runs_, "--set", "run_name=dead", "--set",
                               "sim_timeout_ms=250", "--set", "sim_attempts=20"});
  const double deadline = MonotonicSeconds() + 60.0;
  while (episodes_ < 2 && MonotonicSeconds() < deadline) bus_->Handle(50);
  ASSERT_GE(episodes_, 2);
  sim->Stop(SIGKILL);
  const int status = RunUntilExit(agent, 30.0);
  ASSERT_TRUE(WIFEXITED(status)) << "agent hung after its sim died";
  EXPECT_EQ(WEXITSTATUS(status), 3);
  ASSERT_TRUE(std::filesystem::exists(runs_ + "/dead/checkpoint.bnn"));
  // The checkpoint written on the way out loads: a new sim, the run resumed for an evaluation
  // that starts from the training episodes done before the sim died.
  const int done = episodes_;
  sim = std::make_unique<testing::ChildProcess>(
      std::vector<std::string>{kSim, "--task", "FetchReach", "--envs", "2"});
  evals_.clear();
  testing::ChildProcess eval({kAgent, "--resume", runs_ + "/dead", "--eval", "2"});
  const int eval_status = RunUntilExit(eval, 120.0);
  ASSERT_TRUE(WIFEXITED(eval_status));
  EXPECT_EQ(WEXITSTATUS(eval_status), 0);
  ASSERT_EQ(evals_.size(), 1u);
  EXPECT_EQ(evals_[0].run_id, "dead");
  EXPECT_EQ(evals_[0].num_episodes, 2);
  EXPECT_GE(evals_[0].episode, 2);
  EXPECT_LE(evals_[0].episode, done);
}

TEST_F(AgentNetnsTest, BayesOnWithoutServiceRunsDegradedAndKeepsTraining) {
  testing::ChildProcess sim({kSim, "--task", "FetchReach", "--envs", "2"});
  testing::ChildProcess agent({kAgent, "--config", kConfig, "--episodes", "4", "--bayes", "on",
                               "--set", "runs_dir=" + runs_, "--set", "run_name=degraded", "--set",
                               "eval_episodes=2", "--set", "bayes_timeout_ms=2"});
  const int status = RunUntilExit(agent, 120.0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(episodes_, 4);
  EXPECT_GE(stats_.degraded_steps, 4 * 50 / 2);  // every step of both envs fell back
  EXPECT_GT(stats_.updates, 0);
}

TEST_F(AgentNetnsTest, BadConfigStopsStartupNamingTheKey) {
  std::filesystem::create_directories(runs_);
  const std::string err = runs_ + "/bad_config.stderr";
  testing::ChildProcess agent({kAgent, "--config", kConfig, "--set", "sac.gama=0.9"}, err);
  const int status = RunUntilExit(agent, 30.0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  std::ifstream in(err);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("'sac.gama'"), std::string::npos) << "stderr: " << text;
}

}  // namespace
}  // namespace bdrl
