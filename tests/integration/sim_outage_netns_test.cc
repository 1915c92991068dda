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

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "bdrl/episode_summary_t.hpp"
#include "bdrl/heartbeat_t.hpp"
#include "bdrl/sim_batch_observation_t.hpp"
#include "common/clock.h"
#include "common/lcm_bus.h"
#include "logger/csv_writer.h"
#include "sim_service/sim_protocol.h"
#include "support/child_process.h"
#include "support/handle_until.h"
#include "support/heartbeat_counter.h"
#include "support/launched_run.h"

namespace bdrl {
namespace {

const std::string kLaunch = BDRL_BINARY_DIR "/launcher/bdrl-launch";
const std::string kConfig = BDRL_SOURCE_DIR "/configs/sac_her_reach.yaml";

constexpr int kEpisodes = 40;
constexpr int kEvalEpisodes = 2;                             // the final evaluation only
constexpr int64_t kRecords = kEpisodes + kEvalEpisodes + 1;  // episodes and the result
constexpr int kSteps = 50;                                   // FetchReach's horizon

std::string Read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int64_t Counter(const heartbeat_t& b, const std::string& name) {
  return bdrl::testing::HeartbeatCounter(b, name);
}

class SimOutageNetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    BDRL_SKIP_WITHOUT_NETNS();
    runs_ = ::testing::TempDir() + "/sim_outage_netns_runs";
    std::filesystem::remove_all(runs_);
    bus_ = std::make_unique<LcmBus>();
    bus_->Subscribe<heartbeat_t>(
        "HEARTBEAT",
        [this](const std::string&, const heartbeat_t& b) {
          if (b.run_id != run_) return;
          pids_[b.service].insert(b.pid);
          if (b.service == "bdrl-agent") agent_ = b;
        },
        nullptr, 200);
    bus_->Subscribe<episode_summary_t>(
        "AGENT_EPISODE",
        [this](const std::string&, const episode_summary_t& s) {
          if (s.run_id == run_ && !s.evaluation) episode_ = std::max(episode_, s.episode);
        },
        nullptr, 1000);
    // The step of the newest reply: where the agent's lockstep stands when the sim stops.
    bus_->Subscribe<sim_batch_observation_t>(
        sim::kSimObservationBatchChannel,
        [this](const std::string&, const sim_batch_observation_t& r) {
          if (r.run_id == run_ && r.num_observations > 0) last_step_ = r.observations[0].step;
        },
        nullptr, 1000);
  }

  std::unique_ptr<testing::ChildProcess> Launch(const std::string& run,
                                                const std::vector<std::string>& extra) {
    run_ = run;
    std::vector<std::string> argv{kLaunch,
                                  "--no-dashboard",
                                  "--no-render",
                                  "--run-name",
                                  run,
                                  "--progress",
                                  "5",
                                  "--config",
                                  kConfig,
                                  "--episodes",
                                  std::to_string(kEpisodes),
                                  "--set",
                                  "runs_dir=" + runs_,
                                  "--set",
                                  "eval_every=0",
                                  "--set",
                                  "eval_episodes=" + std::to_string(kEvalEpisodes),
                                  "--set",
                                  "checkpoint_every=0",
                                  "--set",
                                  "updates_per_step=0.05",
                                  "--set",
                                  "batch_size=64"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return std::make_unique<testing::ChildProcess>(argv);
  }

  template <typename Done>
  bool HandleUntil(Done done, double timeout_s) {
    const double deadline = MonotonicSeconds() + timeout_s;
    while (!done()) {
      if (MonotonicSeconds() > deadline) return false;
      bus_->Handle(50);
    }
    return true;
  }

  bool WaitForEpisode(int64_t episode) {
    return HandleUntil([&] { return episode_ >= episode; }, 300.0);
  }

  // Waits until the agent's heartbeat shows more outage waits than `before` (it has waited out
  // its attempts, about 3 s after the sim stopped).
  bool WaitForOutage(int64_t before) {
    return HandleUntil([&] { return Counter(agent_, "sim_outages") > before; }, 60.0);
  }

  int SimPid() {
    EXPECT_FALSE(pids_["bdrl-sim"].empty());
    return pids_["bdrl-sim"].empty() ? -1 : *pids_["bdrl-sim"].rbegin();
  }

  int WaitForExit(testing::ChildProcess& launcher) {
    return testing::HandleUntilExit(*bus_, launcher, 300.0);
  }

  std::string Dir() const { return runs_ + "/" + run_; }

  // Every training episode once in episodes.csv, the evaluation's episodes too, and the
  // launcher's records check passed.
  void ExpectEveryEpisodeOnce(int rc) {
    EXPECT_EQ(rc, 0);
    testing::ExpectEveryEpisodeOnce(Dir(), kEpisodes, kEvalEpisodes, kSteps, kRecords);
  }

  int64_t SummaryDiscarded() {
    const auto j = nlohmann::json::parse(Read(Dir() + "/summary.json"));
    return j.at("discarded_episodes").get<int64_t>();
  }

  std::string runs_, run_;
  std::unique_ptr<LcmBus> bus_;
  std::map<std::string, std::set<int>> pids_;
  heartbeat_t agent_{};
  int64_t episode_ = -1;
  int last_step_ = -1;
};

TEST_F(SimOutageNetnsTest, StoppedSimPastTheAttemptsIsWaitedFor) {
  auto launcher = Launch("stopped", {});  // hang timeout 30 s: the same sim comes back
  ASSERT_TRUE(WaitForEpisode(6));
  const int sim = SimPid();
  ASSERT_EQ(kill(sim, SIGSTOP), 0);
  // Past the 30 attempts of 100 ms, where the agent used to stop with exit 3.
  const bool waited = WaitForOutage(0);
  const heartbeat_t during = agent_;
  ASSERT_EQ(kill(sim, SIGCONT), 0);
  ASSERT_TRUE(waited) << "the agent's heartbeat never showed it waiting for bdrl-sim";
  EXPECT_EQ(during.state, heartbeat_t::STATE_WARN);
  EXPECT_EQ(during.message, "waiting for bdrl-sim to answer again");
  ExpectEveryEpisodeOnce(WaitForExit(*launcher));
  EXPECT_EQ(pids_["bdrl-sim"].size(), 1u) << "the sim was restarted";
  EXPECT_EQ(SummaryDiscarded(), 0);  // the stopped sim kept its episodes
  const std::string log = Read(Dir() + "/logs/bdrl-agent.log");
  EXPECT_NE(log.find("bdrl-sim has not answered env"), std::string::npos) << log;
  EXPECT_NE(log.find("bdrl-sim answered again after"), std::string::npos) << log;
}

TEST_F(SimOutageNetnsTest, HungSimIsReplacedAndItsPartialEpisodesAreRunAgain) {
  // Hang timeout 8 s, restart 1 s later: the agent waits 8 + 1 + 10 s after its attempts.
  auto launcher = Launch("replaced", {"--hang-timeout", "8", "--restart-delay", "1"});
  // Stop the sim where the agent is stepping: stopped while it waits for a RESET's reply, the
  // new sim would take the retransmitted RESET and nothing would be lost. Such a try is
  // continued (before the hang timeout) and repeated a few batches later.
  bool stepping = false;
  int sim = -1;
  for (int attempt = 0; attempt < 4 && !stepping; ++attempt) {
    ASSERT_TRUE(WaitForEpisode(4 + 8 * attempt));
    // Into the next batch's steps (an episode is published right after its last step).
    ASSERT_TRUE(HandleUntil([&] { return last_step_ >= 1 && last_step_ <= 30; }, 60.0));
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
  ASSERT_TRUE(HandleUntil([&] { return pids_["bdrl-sim"].size() >= 2; }, 60.0))
      << "bdrl-sim was not restarted";
  ExpectEveryEpisodeOnce(WaitForExit(*launcher));
  const std::string launch = Read(Dir() + "/logs/launch.log");
  EXPECT_NE(launch.find("bdrl-sim#0 sent no heartbeat for 8 s: killed as hung"), std::string::npos)
      << launch;
  EXPECT_NE(launch.find("restarted bdrl-sim#0"), std::string::npos) << launch;
  // The batch's two partial episodes: counted on the heartbeat and in summary.json.
  EXPECT_EQ(SummaryDiscarded(), 2);
  EXPECT_EQ(Counter(agent_, "discarded_episodes"), 2);
  const std::string log = Read(Dir() + "/logs/bdrl-agent.log");
  EXPECT_NE(log.find("(a restarted bdrl-sim): discarded the 2 partial episodes"), std::string::npos)
      << log;
}

TEST_F(SimOutageNetnsTest, SimStoppedForGoodEndsTheRunAfterTheBound) {
  // No hang detection, so nothing replaces the sim; the agent waits 2 s after its attempts.
  auto launcher = Launch("gave_up", {"--hang-timeout", "0", "--sim-outage", "2"});
  ASSERT_TRUE(WaitForEpisode(4));
  const int sim = SimPid();
  ASSERT_EQ(kill(sim, SIGSTOP), 0);
  // The launcher's stop of the services continues the stopped sim (Supervisor::Stop).
  EXPECT_EQ(WaitForExit(*launcher), 3);
  const std::string log = Read(Dir() + "/logs/bdrl-agent.log");
  EXPECT_NE(log.find("waiting up to 2 s more"), std::string::npos) << log;
  EXPECT_NE(log.find("after 30 attempts of 100 ms and 2 s more waiting for it to come back"),
            std::string::npos)
      << log;
  EXPECT_FALSE(std::filesystem::exists(Dir() + "/summary.json"));
}

}  // namespace
}  // namespace bdrl
