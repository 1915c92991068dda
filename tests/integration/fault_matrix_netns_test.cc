// The rows of the fault matrix (docs/reliability.md, "The fault matrix") that no other test
// holds, each a short SAC FetchReach run (40 episodes, 2 envs) under bdrl-launch in a private
// network namespace, with one fault at episode 6. Each row asserts the run's outcome and that
// episodes.csv and the event log hold every completed episode exactly once:
//  - bdrl-sim killed (SIGKILL): restarted by the launcher, the batch it held run again;
//  - bdrl-uncertainty stopped (SIGSTOP) for 12 s, Bayes on: the agent waits out its lockstep
//    timeout, acts with the policy meanwhile (counted as degraded steps), and the same service
//    answers again once continued;
//  - bdrl-render killed (SIGKILL) while recording: restarted; the new one renders every episode
//    recorded after it came up (the final evaluation's at least), which is all the drain waits
//    for, and the episodes the dead one had not rendered are made from the run's LCM log at the
//    end, so every recorded episode has its video;
//  - bdrl-render stopped and left stopped: killed as hung and restarted, the same way;
//  - bdrl-agent stopped: killed as hung (the launcher exits 137 and names --resume), and the
//    resumed run completes from the agent's checkpoint, episode for episode the run without the
//    fault;
//  - bdrl-agent killed with Bayes on, then resumed: bdrl-uncertainty drops the abandoned
//    timeline's episodes from its replay.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "bdrl/sim_state_t.hpp"
#include "lcmtypes/lcm_validate.h"
#include "logger/event_log.h"
#include "sim_service/sim_protocol.h"
#include "support/launched_run.h"

namespace bdrl {
namespace {

using testing::LaunchedRun;

const std::string kLaunch = BDRL_BINARY_DIR "/launcher/bdrl-launch";
const std::string kConfig = BDRL_SOURCE_DIR "/configs/sac_her_reach.yaml";

constexpr int kEpisodes = 40;
constexpr int kEvalEpisodes = 2;                             // the final evaluation only
constexpr int64_t kRecords = kEpisodes + kEvalEpisodes + 1;  // episodes and the result
constexpr int kSteps = 50;                                   // FetchReach's horizon
constexpr int kFaultAt = 6;                                  // training episode of the fault

std::vector<std::string> RunArgs(std::vector<std::string> extra, int episodes = kEpisodes,
                                 const std::string& updates_per_step = "0.05") {
  return testing::ShortRunArgs(kConfig, episodes, 0, kEvalEpisodes, 0, updates_per_step, extra);
}

class FaultMatrixNetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    BDRL_SKIP_WITHOUT_NETNS();
    runs_ = ::testing::TempDir() + "/fault_matrix_netns_runs";
  }
  std::string runs_;
};

TEST_F(FaultMatrixNetnsTest, KilledSimIsRestartedAndItsBatchRunAgain) {
  LaunchedRun run(runs_, "sim_killed");
  run.Start(kLaunch, RunArgs({"--no-render"}));
  ASSERT_TRUE(run.WaitForEpisode(kFaultAt));
  const int sim = run.Pid("bdrl-sim");
  ASSERT_GT(sim, 0);
  ASSERT_EQ(kill(sim, SIGKILL), 0);
  const int rc = run.WaitForExit();
  EXPECT_EQ(rc, 0) << run.LaunchLog();
  EXPECT_NE(run.LaunchLog().find("restarted bdrl-sim#0 (restart 1)"), std::string::npos);
  EXPECT_EQ(run.PidCount("bdrl-sim"), 2u);
  run.ExpectEveryEpisodeOnce(kEpisodes, kEvalEpisodes, kSteps, kRecords);
  // The new sim held none of the batch's envs: their partial episodes were discarded and run
  // again (none when the kill fell between two batches), and the summary counts them.
  const auto summary = nlohmann::json::parse(testing::ReadFile(run.Dir() + "/summary.json"));
  EXPECT_GE(summary.at("discarded_episodes").get<int64_t>(), 0);
  EXPECT_LE(summary.at("discarded_episodes").get<int64_t>(), 2);
}

TEST_F(FaultMatrixNetnsTest, StoppedUncertaintyServiceDegradesToThePolicyAndAnswersAgain) {
  LaunchedRun run(runs_, "uncertainty_stopped");
  run.Start(kLaunch, RunArgs({"--no-render", "--set", "bayes=true"}));
  ASSERT_TRUE(run.WaitForEpisode(kFaultAt));
  const int service = run.Pid("bdrl-uncertainty");
  ASSERT_GT(service, 0);
  ASSERT_EQ(kill(service, SIGSTOP), 0);
  // The agent waits bayes_lockstep_timeout_ms (10 s) for the step's reply, then acts with the
  // policy at bayes_timeout_ms a step: its heartbeat counts the degraded steps.
  const bool degraded =
      run.HandleUntil([&] { return run.Counter("bdrl-agent", "bayes_degraded_steps") > 0; }, 60);
  kill(service, SIGCONT);
  ASSERT_TRUE(degraded);
  const int rc = run.WaitForExit();
  EXPECT_EQ(rc, 0) << run.LaunchLog();
  EXPECT_EQ(run.PidCount("bdrl-uncertainty"), 1u);  // the same process, never restarted
  run.ExpectEveryEpisodeOnce(kEpisodes, kEvalEpisodes, kSteps, kRecords);
  const auto summary = nlohmann::json::parse(testing::ReadFile(run.Dir() + "/summary.json"));
  EXPECT_EQ(summary.at("discarded_episodes").get<int64_t>(), 0);
}

// Render rows: a longer run (80 episodes, one update per env step), so that it goes on well
// after the hang is detected (6 s) and the renderer restarted, on a fast machine too (at 0.3
// updates a step the run can end within those 6 s); every 10th batch of 2 episodes is
// recorded, and the final evaluation's 2 episodes.
constexpr int kRenderEpisodes = 80;
constexpr int64_t kRenderRecords = kRenderEpisodes + kEvalEpisodes + 1;

std::vector<std::string> RenderArgs(std::vector<std::string> extra) {
  std::vector<std::string> args =
      RunArgs({"--set", "record_every=10", "--set", "record_eval=true"}, kRenderEpisodes, "1.0");
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

// The launcher's drain line, "bdrl-render: D of N recorded episodes done...": D and N.
std::pair<int, int> DrainCounts(const std::string& log) {
  const std::regex line("bdrl-render: (-?[0-9]+) of (-?[0-9]+) recorded episodes done");
  std::smatch m;
  if (!std::regex_search(log, m, line)) return {-1, -1};
  return {std::stoi(m[1]), std::stoi(m[2])};
}

// The restarted renderer finished every episode recorded since it started (the drain did not
// wait out its timeout for episodes that died with the old one), at least the evaluation's.
void ExpectRestartedRendererCaughtUp(LaunchedRun& run) {
  const auto [done, owed] = DrainCounts(run.LaunchLog());
  EXPECT_GE(done, owed) << run.LaunchLog();  // more when one came in before its first beat
  EXPECT_GE(owed, kEvalEpisodes) << run.LaunchLog();
  EXPECT_GE(run.Counter("bdrl-render", "episodes_rendered"), kEvalEpisodes);
}

// Every recorded episode of the run (an episode whose last SIM_STATE its LCM log holds) has its
// row in videos/index.csv and its file, and the launch log says so.
void ExpectEveryRecordedEpisodeHasAVideo(LaunchedRun& run) {
  int64_t recorded = 0;
  for (const std::string& path : logger::ListRotatedLogs(run.Dir() + "/log.lcmlog")) {
    for (const logger::LogEvent& e : logger::ReadEventLog(path)) {
      sim_state_t state;
      if (e.channel == sim::kSimStateChannel &&
          DecodeLcm(e.data.data(), e.data.size(), &state).ok() && state.last) {
        ++recorded;
      }
    }
  }
  EXPECT_GE(recorded, kEvalEpisodes + 8);  // every 10th of 80 episodes, 2 envs, the evaluation
  const std::vector<logger::CsvRow> rows =
      logger::ParseCsv(testing::ReadFile(run.Dir() + "/videos/index.csv"));
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(static_cast<int64_t>(rows.size()) - 1, recorded);
  for (size_t i = 1; i < rows.size(); ++i) {
    EXPECT_TRUE(std::filesystem::exists(run.Dir() + "/videos/" + rows[i].at(0))) << rows[i].at(0);
  }
  const std::string n = std::to_string(recorded);
  EXPECT_NE(
      run.LaunchLog().find("bdrl-render: " + n + " of " + n + " recorded episodes have a video"),
      std::string::npos)
      << run.LaunchLog();
}

TEST_F(FaultMatrixNetnsTest, KilledRenderIsRestartedAndTheRunCompletes) {
  LaunchedRun run(runs_, "render_killed");
  run.Start(kLaunch, RenderArgs({}));
  ASSERT_TRUE(run.WaitForEpisode(kFaultAt));
  const int render = run.Pid("bdrl-render");
  ASSERT_GT(render, 0);
  ASSERT_EQ(kill(render, SIGKILL), 0);
  const int rc = run.WaitForExit();
  EXPECT_EQ(rc, 0) << run.LaunchLog();
  EXPECT_NE(run.LaunchLog().find("restarted bdrl-render (restart 1)"), std::string::npos)
      << run.LaunchLog();
  EXPECT_EQ(run.PidCount("bdrl-render"), 2u);
  run.ExpectEveryEpisodeOnce(kRenderEpisodes, kEvalEpisodes, kSteps, kRenderRecords);
  ExpectRestartedRendererCaughtUp(run);
  ExpectEveryRecordedEpisodeHasAVideo(run);
}

TEST_F(FaultMatrixNetnsTest, StoppedRenderIsKilledAsHungAndRestarted) {
  LaunchedRun run(runs_, "render_stopped");
  run.Start(kLaunch, RenderArgs({"--hang-timeout", "6"}));
  ASSERT_TRUE(run.WaitForEpisode(kFaultAt));
  const int render = run.Pid("bdrl-render");
  ASSERT_GT(render, 0);
  ASSERT_EQ(kill(render, SIGSTOP), 0);
  ASSERT_TRUE(run.HandleUntil([&] { return run.PidCount("bdrl-render") == 2; }, 60));
  const int rc = run.WaitForExit();
  EXPECT_EQ(rc, 0) << run.LaunchLog();
  const std::string log = run.LaunchLog();
  EXPECT_NE(log.find("bdrl-render sent no heartbeat for"), std::string::npos) << log;
  EXPECT_NE(log.find("killed as hung"), std::string::npos) << log;
  run.ExpectEveryEpisodeOnce(kRenderEpisodes, kEvalEpisodes, kSteps, kRenderRecords);
  ExpectRestartedRendererCaughtUp(run);
  ExpectEveryRecordedEpisodeHasAVideo(run);
}

// What a run's episodes.csv says each episode did, keyed by (evaluation, episode, env): the
// columns a deterministic run fixes (not times, run ids or timelines).
std::map<std::tuple<std::string, std::string, std::string>, std::vector<std::string>> Outcomes(
    const std::string& dir) {
  const std::vector<logger::CsvRow> rows =
      logger::ParseCsv(testing::ReadFile(dir + "/episodes.csv"));
  std::map<std::tuple<std::string, std::string, std::string>, std::vector<std::string>> out;
  if (rows.empty()) return out;
  const auto col = [&](const std::string& name) {
    const auto it = std::find(rows[0].begin(), rows[0].end(), name);
    EXPECT_NE(it, rows[0].end()) << name;
    return static_cast<size_t>(it - rows[0].begin());
  };
  const size_t evaluation = col("evaluation"), episode = col("episode"), env = col("env_id");
  const std::vector<size_t> fixed{col("episode_return"), col("success"), col("length"),
                                  col("env_steps")};
  for (size_t i = 1; i < rows.size(); ++i) {
    std::vector<std::string>& values =
        out[{rows[i].at(evaluation), rows[i].at(episode), rows[i].at(env)}];
    for (const size_t c : fixed) values.push_back(rows[i].at(c));
  }
  return out;
}

TEST_F(FaultMatrixNetnsTest, StoppedAgentIsKilledAsHungAndTheRunResumes) {
  const std::vector<std::string> args = RunArgs(
      {"--no-render", "--hang-timeout", "6", "--set", "checkpoint_every=10"}, kEpisodes, "0.3");
  // The same run without a fault, for the resumed one to repeat.
  LaunchedRun whole(runs_, "agent_whole");
  whole.Start(kLaunch, args);
  ASSERT_EQ(whole.WaitForExit(), 0) << whole.LaunchLog();
  LaunchedRun run(runs_, "agent_stopped");
  run.Start(kLaunch, args);
  ASSERT_TRUE(run.WaitForEpisode(16));  // past the checkpoint at 10
  const int agent = run.Pid("bdrl-agent");
  ASSERT_GT(agent, 0);
  ASSERT_EQ(kill(agent, SIGSTOP), 0);
  EXPECT_EQ(run.WaitForExit(), 128 + SIGKILL);
  const std::string log = run.LaunchLog();
  EXPECT_NE(log.find("bdrl-agent sent no heartbeat for 6 s: killed as hung"), std::string::npos)
      << log;
  EXPECT_NE(log.find("bdrl-launch --resume " + run.Dir()), std::string::npos) << log;
  // The resumed run completes from the checkpoint at 10, every episode once.
  LaunchedRun resumed(runs_, "agent_stopped", /*keep=*/true);
  resumed.Start(kLaunch, {"--no-dashboard", "--no-render", "--resume", run.Dir()});
  EXPECT_EQ(resumed.WaitForExit(), 0) << resumed.LaunchLog();
  resumed.ExpectEveryEpisodeOnce(kEpisodes, kEvalEpisodes, kSteps, kRecords);
  // A plain run resumed from its checkpoint is the uninterrupted run: every training and
  // evaluation episode has the same return, success and step count (the checkpoint holds the
  // learner, its random streams and the replay; the agent seeds every reset).
  const auto expected = Outcomes(whole.Dir());
  ASSERT_EQ(expected.size(), static_cast<size_t>(kEpisodes + kEvalEpisodes));
  EXPECT_EQ(Outcomes(run.Dir()), expected);
}

// The agent killed with Bayes on, then resumed from its checkpoint at episode 10: bdrl-uncertainty
// saved its state at the end of the killed run, with the episodes past 10 that the agent then
// abandoned; at the resumed agent's first episode it drops them from its replay, so at the end it
// holds the resumed timeline's episodes, not those plus the abandoned ones.
TEST_F(FaultMatrixNetnsTest, KilledBayesAgentResumesAndTheServiceRollsBack) {
  LaunchedRun run(runs_, "bayes_resumed");
  run.Start(kLaunch, RunArgs({"--no-render", "--set", "bayes=true", "--set", "checkpoint_every=10"},
                             kEpisodes, "0.3"));
  ASSERT_TRUE(run.WaitForEpisode(16));  // past the checkpoint at 10
  const int agent = run.Pid("bdrl-agent");
  ASSERT_GT(agent, 0);
  ASSERT_EQ(kill(agent, SIGKILL), 0);
  EXPECT_EQ(run.WaitForExit(), 128 + SIGKILL);
  const int64_t held = run.Counter("bdrl-uncertainty", "episodes_held");
  ASSERT_GT(held, 10) << "the service held no episode past the checkpoint";
  LaunchedRun resumed(runs_, "bayes_resumed", /*keep=*/true);
  resumed.Start(kLaunch, {"--no-dashboard", "--no-render", "--resume", run.Dir()});
  EXPECT_EQ(resumed.WaitForExit(), 0) << resumed.LaunchLog();
  resumed.ExpectEveryEpisodeOnce(kEpisodes, kEvalEpisodes, kSteps, kRecords);
  // The service saved at the end of the killed run, at least what its last beat showed.
  const std::string log = testing::ReadFile(run.Dir() + "/logs/bdrl-uncertainty.log");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      log, m,
      std::regex("the agent resumed at episode 10 while ([0-9]+) were held: dropped the ([0-9]+) "
                 "newest")))
      << log;
  const int64_t saved = std::stoll(m[1]);
  EXPECT_GE(saved, held);
  EXPECT_EQ(std::stoll(m[2]), saved - 10);
  EXPECT_EQ(resumed.Counter("bdrl-uncertainty", "rolled_back_episodes"), saved - 10);
  // Every training episode of the resumed timeline at most once: 10 from the checkpoint, the
  // rest live (the last batch may be cut by the run's end).
  const int64_t end_held = resumed.Counter("bdrl-uncertainty", "episodes_held");
  EXPECT_LE(end_held, kEpisodes);
  EXPECT_GE(end_held, kEpisodes - 2);
}

}  // namespace
}  // namespace bdrl
