// bdrl-uncertainty killed (SIGKILL) before its first checkpoint, under bdrl-launch in a private
// network namespace (SAC + Bayes on FetchReach, 120 episodes): the launcher restarts it, the new
// process starts with nothing, the agent sees its new pid on the heartbeat and re-sends the
// training episodes it had sent; the new process reports them as regained, the agent counts
// the restart and the re-sent episodes, and the run completes.
#include <gtest/gtest.h>
#include <signal.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "bdrl/episode_summary_t.hpp"
#include "bdrl/heartbeat_t.hpp"
#include "common/clock.h"
#include "common/lcm_bus.h"
#include "support/child_process.h"
#include "support/heartbeat_counter.h"

namespace bdrl {
namespace {

const std::string kLaunch = BDRL_BINARY_DIR "/launcher/bdrl-launch";
const std::string kConfig = BDRL_SOURCE_DIR "/configs/sac_her_reach.yaml";
// Long enough that, on an idle machine too, the run goes on for seconds after the restart: the
// agent hears the new pid on a heartbeat (1 Hz), re-sends, and the service reports the regained
// episodes on its next beat.
constexpr int kEpisodes = 120;
constexpr int kKillAfter = 12;  // training episodes published before the kill, at least

std::string Read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int64_t Counter(const heartbeat_t& b, const std::string& name) {
  return bdrl::testing::HeartbeatCounter(b, name);
}

TEST(BayesRestartNetnsTest, KilledServiceRegainsTheEpisodesItHad) {
  BDRL_SKIP_WITHOUT_NETNS();
  const std::string runs = ::testing::TempDir() + "/bayes_restart_netns_runs";
  const std::string run = "bayes_restart";
  std::filesystem::remove_all(runs);
  LcmBus bus;
  std::map<int, heartbeat_t> service;  // bdrl-uncertainty's newest beat per pid
  std::vector<int> pids;               // in order of appearance
  heartbeat_t agent{};
  int64_t episode = -1;
  bus.Subscribe<heartbeat_t>(
      "HEARTBEAT",
      [&](const std::string&, const heartbeat_t& b) {
        if (b.run_id != run) return;
        if (b.service == "bdrl-agent") agent = b;
        if (b.service != "bdrl-uncertainty") return;
        if (service.count(b.pid) == 0) pids.push_back(b.pid);
        service[b.pid] = b;
      },
      nullptr, 200);
  bus.Subscribe<episode_summary_t>(
      "AGENT_EPISODE",
      [&](const std::string&, const episode_summary_t& s) {
        if (s.run_id == run && !s.evaluation) episode = std::max(episode, s.episode);
      },
      nullptr, 1000);
  const auto handle_until = [&](auto done, double timeout_s) {
    const double deadline = MonotonicSeconds() + timeout_s;
    while (!done()) {
      if (MonotonicSeconds() > deadline) return false;
      bus.Handle(50);
    }
    return true;
  };
  // A small update budget; no checkpoint before the end (checkpoint_every 100).
  testing::ChildProcess launcher({kLaunch,
                                  "--no-dashboard",
                                  "--no-render",
                                  "--run-name",
                                  run,
                                  "--restart-delay",
                                  "1",
                                  "--config",
                                  kConfig,
                                  "--bayes",
                                  "on",
                                  "--episodes",
                                  std::to_string(kEpisodes),
                                  "--set",
                                  "runs_dir=" + runs,
                                  "--set",
                                  "eval_every=0",
                                  "--set",
                                  "eval_episodes=2",
                                  "--set",
                                  "updates_per_step=0.05",
                                  "--set",
                                  "batch_size=64",
                                  "--set",
                                  "uncertainty.updates_per_episode=2",
                                  "--set",
                                  "uncertainty.warmup_episodes=4",
                                  "--set",
                                  "uncertainty.warmup_updates=4",
                                  "--set",
                                  "bayes_lockstep_timeout_ms=2000"});
  ASSERT_TRUE(handle_until([&] { return episode >= kKillAfter - 1 && !pids.empty(); }, 300.0));
  const int first = pids.front();
  ASSERT_EQ(Counter(service[first], "checkpoint_episodes"), 0) << "checkpointed already";
  ASSERT_EQ(kill(first, SIGKILL), 0);
  // The new process, and the agent's re-sending of what it had.
  ASSERT_TRUE(handle_until([&] { return pids.size() >= 2; }, 60.0)) << "not restarted";
  const int second = pids.back();
  ASSERT_TRUE(handle_until(
      [&] { return Counter(service[second], "regained_episodes") >= kKillAfter; }, 60.0))
      << "the restarted service regained " << Counter(service[second], "regained_episodes");
  const double deadline = MonotonicSeconds() + 300.0;
  while (launcher.running() && MonotonicSeconds() < deadline) bus.Handle(50);
  const int status = launcher.Stop();
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(Counter(agent, "bayes_restarts"), 1);
  EXPECT_GE(Counter(agent, "bayes_resent_episodes"), Counter(service[second], "regained_episodes"));
  // It holds every training episode: those regained and those that came live.
  EXPECT_GE(Counter(service[second], "episodes_held"), kEpisodes - 2)
      << "lost on the wire, at most the batch in flight at the kill";
  const std::string dir = runs + "/" + run;
  const std::string agent_log = Read(dir + "/logs/bdrl-agent.log");
  EXPECT_NE(
      agent_log.find("bdrl-uncertainty restarted (pid " + std::to_string(first) + " -> " +
                     std::to_string(second) + ") holding 0 episodes: re-sending episodes 0.."),
      std::string::npos)
      << agent_log;
  EXPECT_NE(Read(dir + "/logs/bdrl-uncertainty.log").find("regained"), std::string::npos);
}

}  // namespace
}  // namespace bdrl
