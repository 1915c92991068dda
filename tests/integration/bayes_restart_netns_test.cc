// bdrl-uncertainty killed (SIGKILL) before its first checkpoint, under bdrl-launch in a private
// network namespace (SAC + Bayes on FetchReach, 120 episodes): the launcher restarts it, the new
// process starts with nothing, the agent sees its new pid on the heartbeat and re-sends the
// training episodes it had sent; the new process reports them as regained, the agent counts
// the restart and the re-sent episodes, and the run completes.
#include <gtest/gtest.h>
#include <signal.h>

#include <string>
#include <vector>

#include "support/launched_run.h"

namespace bdrl {
namespace {

const std::string kLaunch = BDRL_BINARY_DIR "/launcher/bdrl-launch";
const std::string kConfig = BDRL_SOURCE_DIR "/configs/sac_her_reach.yaml";
// Long enough that, on an idle machine too, the run goes on for seconds after the restart: the
// agent hears the new pid on a heartbeat (1 Hz), re-sends, and the service reports the regained
// episodes on its next beat.
constexpr int kEpisodes = 120;
constexpr int kKillAfter = 12;  // training episodes the killed process held, at least

TEST(BayesRestartNetnsTest, KilledServiceRegainsTheEpisodesItHad) {
  BDRL_SKIP_WITHOUT_NETNS();
  testing::LaunchedRun run(::testing::TempDir() + "/bayes_restart_netns_runs", "bayes_restart");
  // A small update budget; no checkpoint before the end (checkpoint_every 100).
  run.Start(kLaunch, {"--no-dashboard",  "--no-render",
                      "--restart-delay", "1",
                      "--config",        kConfig,
                      "--bayes",         "on",
                      "--episodes",      std::to_string(kEpisodes),
                      "--set",           "eval_every=0",
                      "--set",           "eval_episodes=2",
                      "--set",           "updates_per_step=0.05",
                      "--set",           "batch_size=64",
                      "--set",           "uncertainty.updates_per_episode=2",
                      "--set",           "uncertainty.warmup_episodes=4",
                      "--set",           "uncertainty.warmup_updates=4",
                      "--set",           "bayes_lockstep_timeout_ms=2000"});
  const std::string kService = "bdrl-uncertainty";
  // Killed once a beat of it held kKillAfter episodes: a beat sent after the agent's episodes,
  // so the agent (subscribed to heartbeats before its first episode) heard this pid too.
  ASSERT_TRUE(run.HandleUntil(
      [&] {
        const std::vector<int> pids = run.Pids(kService);
        return !pids.empty() && run.Counter(kService, pids.front(), "episodes_held") >= kKillAfter;
      },
      300.0));
  const int first = run.Pids(kService).front();
  ASSERT_EQ(run.Counter(kService, first, "checkpoint_episodes"), 0) << "checkpointed already";
  ASSERT_EQ(kill(first, SIGKILL), 0);
  // The new process, and the agent's re-sending of what it had.
  ASSERT_TRUE(run.HandleUntil([&] { return run.Pids(kService).size() >= 2; }, 60.0))
      << "not restarted";
  const int second = run.Pids(kService).back();
  ASSERT_TRUE(run.HandleUntil(
      [&] { return run.Counter(kService, second, "regained_episodes") >= kKillAfter; }, 60.0))
      << "the restarted service regained " << run.Counter(kService, second, "regained_episodes");
  EXPECT_EQ(run.WaitForExit(), 0) << run.LaunchLog();
  EXPECT_EQ(run.Counter("bdrl-agent", "bayes_restarts"), 1);
  EXPECT_GE(run.Counter("bdrl-agent", "bayes_resent_episodes"),
            run.Counter(kService, second, "regained_episodes"));
  // It holds every training episode: those regained and those that came live.
  EXPECT_GE(run.Counter(kService, second, "episodes_held"), kEpisodes - 2)
      << "lost on the wire, at most the batch in flight at the kill";
  const std::string agent_log = testing::ReadFile(run.Dir() + "/logs/bdrl-agent.log");
  EXPECT_NE(
      agent_log.find("bdrl-uncertainty restarted (pid " + std::to_string(first) + " -> " +
                     std::to_string(second) + ") holding 0 episodes: re-sending episodes 0.."),
      std::string::npos)
      << agent_log;
  EXPECT_NE(testing::ReadFile(run.Dir() + "/logs/bdrl-uncertainty.log").find("regained"),
            std::string::npos);
}

}  // namespace
}  // namespace bdrl
