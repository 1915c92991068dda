// A bdrl-sim that stops answering mid-run, under bdrl-launch in a private network namespace: a
// short SAC FetchReach run (40 episodes, 2 envs, one bdrl-sim).
//  - Stopped (SIGSTOP) past the agent's 3 s of attempts, then continued before the launcher's
//    hang timeout: the agent waits (and says so on its heartbeat), the same sim answers again,
//    nothing is lost.
//  - Stopped until the launcher kills it as hung and starts a new one: the new one holds no
//    episodes, so the agent discards the batch's partial episodes, counts them, runs them again
//    and completes the run with every episode once in episodes.csv.
//  - Stopped with hang detection off: the agent gives up after its --sim-outage bound with a
//    message saying so and exit 3.
#include <gtest/gtest.h>
#include <signal.h>

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bdrl/heartbeat_t.hpp"
#include "bdrl/sim_batch_observation_t.hpp"
#include "sim_service/sim_protocol.h"
#include "support/launched_run.h"

namespace bdrl {
namespace {

const std::string kLaunch = BDRL_BINARY_DIR "/launcher/bdrl-launch";
const std::string kConfig = BDRL_SOURCE_DIR "/configs/sac_her_reach.yaml";

constexpr int kEpisodes = 40;
constexpr int kEvalEpisodes = 2;                             // the final evaluation only
constexpr int64_t kRecords = kEpisodes + kEvalEpisodes + 1;  // episodes and the result
constexpr int kSteps = 50;                                   // FetchReach's horizon

using testing::ReadFile;

class SimOutageNetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    BDRL_SKIP_WITHOUT_NETNS();
    runs_ = ::testing::TempDir() + "/sim_outage_netns_runs";
    std::filesystem::remove_all(runs_);
  }

  testing::LaunchedRun& Launch(const std::string& run, const std::vector<std::string>& extra) {
    run_ = std::make_unique<testing::LaunchedRun>(runs_, run);
    // The step of the newest reply: where the agent's lockstep stands when the sim stops.
    run_->bus().Subscribe<sim_batch_observation_t>(
        sim::kSimObservationBatchChannel,
        [this, run](const std::string&, const sim_batch_observation_t& r) {
          if (r.run_id == run && r.num_observations > 0) last_step_ = r.observations[0].step;
        },
        nullptr, 1000);
    std::vector<std::string> args{"--no-render"};
    args.insert(args.end(), extra.begin(), extra.end());
    args = testing::ShortRunArgs(kConfig, kEpisodes, 0, kEvalEpisodes, 0, "0.05", args);
    run_->Start(kLaunch, args);
    return *run_;
  }

  int64_t AgentCounter(const std::string& name) { return run_->Counter("bdrl-agent", name); }

  // Waits until the agent's heartbeat shows more outage waits than `before` (it has waited out
  // its attempts, about 3 s after the sim stopped).
  bool WaitForOutage(int64_t before) {
    return run_->HandleUntil([&] { return AgentCounter("sim_outages") > before; }, 60.0);
  }

  int SimPid() {
    EXPECT_GT(run_->PidCount("bdrl-sim"), 0u);
    return run_->Pid("bdrl-sim");
  }

  std::string Dir() const { return run_->Dir(); }

  // Every training episode once in episodes.csv, the evaluation's episodes too, and the
  // launcher's records check passed.
  void ExpectEveryEpisodeOnce(int rc) {
    EXPECT_EQ(rc, 0);
    run_->ExpectEveryEpisodeOnce(kEpisodes, kEvalEpisodes, kSteps, kRecords);
  }

  int64_t SummaryDiscarded() {
    const auto j = nlohmann::json::parse(ReadFile(Dir() + "/summary.json"));
    return j.at("discarded_episodes").get<int64_t>();
  }

  std::string runs_;
  std::unique_ptr<testing::LaunchedRun> run_;
  int last_step_ = -1;
};

TEST_F(SimOutageNetnsTest, StoppedSimPastTheAttemptsIsWaitedFor) {
  testing::LaunchedRun& run = Launch("stopped", {});  // hang timeout 30 s: the same sim comes back
  ASSERT_TRUE(run.WaitForEpisode(6));
  const int sim = SimPid();
  ASSERT_EQ(kill(sim, SIGSTOP), 0);
  // Past the 30 attempts of 100 ms, where the agent used to stop with exit 3.
  const bool waited = WaitForOutage(0);
  const heartbeat_t during = run.Beat("bdrl-agent");
  ASSERT_EQ(kill(sim, SIGCONT), 0);
  ASSERT_TRUE(waited) << "the agent's heartbeat never showed it waiting for bdrl-sim";
  EXPECT_EQ(during.state, heartbeat_t::STATE_WARN);
  EXPECT_EQ(during.message, "waiting for bdrl-sim to answer again");
  ExpectEveryEpisodeOnce(run.WaitForExit());
  EXPECT_EQ(run.PidCount("bdrl-sim"), 1u) << "the sim was restarted";
  EXPECT_EQ(SummaryDiscarded(), 0);  // the stopped sim kept its episodes
  const std::string log = ReadFile(Dir() + "/logs/bdrl-agent.log");
  EXPECT_NE(log.find("bdrl-sim has not answered env"), std::string::npos) << log;
  EXPECT_NE(log.find("bdrl-sim answered again after"), std::string::npos) << log;
}

TEST_F(SimOutageNetnsTest, HungSimIsReplacedAndItsPartialEpisodesAreRunAgain) {
  // Hang timeout 8 s, restart 1 s later: the agent waits 8 + 1 + 10 s after its attempts.
  testing::LaunchedRun& run = Launch("replaced", {"--hang-timeout", "8", "--restart-delay", "1"});
  // Stop the sim where the agent is stepping: stopped while it waits for a RESET's reply, the
  // new sim would take the retransmitted RESET and nothing would be lost. Such a try is
  // continued (before the hang timeout) and repeated a few batches later.
  bool stepping = false;
  int sim = -1;
  for (int attempt = 0; attempt < 4 && !stepping; ++attempt) {
    ASSERT_TRUE(run.WaitForEpisode(4 + 8 * attempt));
    // Into the next batch's steps (an episode is published right after its last step).
    ASSERT_TRUE(run.HandleUntil([&] { return last_step_ >= 1 && last_step_ <= 30; }, 60.0));
    sim = SimPid();
    ASSERT_EQ(kill(sim, SIGSTOP), 0);
    ASSERT_TRUE(WaitForOutage(attempt));
    stepping = last_step_ >= 0 && last_step_ < kSteps;
    if (!stepping) {
      ASSERT_EQ(kill(sim, SIGCONT), 0);
    }
  }
  ASSERT_TRUE(stepping) << "every stop found the agent between episodes (last step " << last_step_
                        << ")";
  // The launcher kills the stopped sim as hung and starts another; the agent is still waiting.
  ASSERT_TRUE(run.HandleUntil([&] { return run.PidCount("bdrl-sim") >= 2; }, 60.0))
      << "bdrl-sim was not restarted";
  ExpectEveryEpisodeOnce(run.WaitForExit());
  const std::string launch = ReadFile(Dir() + "/logs/launch.log");
  EXPECT_NE(launch.find("bdrl-sim#0 sent no heartbeat for 8 s: killed as hung"), std::string::npos)
      << launch;
  EXPECT_NE(launch.find("restarted bdrl-sim#0"), std::string::npos) << launch;
  // The batch's two partial episodes: counted on the heartbeat and in summary.json.
  EXPECT_EQ(SummaryDiscarded(), 2);
  EXPECT_EQ(AgentCounter("discarded_episodes"), 2);
  const std::string log = ReadFile(Dir() + "/logs/bdrl-agent.log");
  EXPECT_NE(log.find("(a restarted bdrl-sim): discarded the 2 partial episodes"), std::string::npos)
      << log;
}

TEST_F(SimOutageNetnsTest, SimStoppedForGoodEndsTheRunAfterTheBound) {
  // No hang detection, so nothing replaces the sim; the agent waits 2 s after its attempts.
  testing::LaunchedRun& run = Launch("gave_up", {"--hang-timeout", "0", "--sim-outage", "2"});
  ASSERT_TRUE(run.WaitForEpisode(4));
  const int sim = SimPid();
  ASSERT_EQ(kill(sim, SIGSTOP), 0);
  // The launcher's stop of the services continues the stopped sim (Supervisor::Stop).
  EXPECT_EQ(run.WaitForExit(), 3);
  const std::string log = ReadFile(Dir() + "/logs/bdrl-agent.log");
  EXPECT_NE(log.find("waiting up to 2 s more"), std::string::npos) << log;
  EXPECT_NE(log.find("after 30 attempts of 100 ms and 2 s more waiting for it to come back"),
            std::string::npos)
      << log;
  EXPECT_FALSE(std::filesystem::exists(Dir() + "/summary.json"));
}

}  // namespace
}  // namespace bdrl
