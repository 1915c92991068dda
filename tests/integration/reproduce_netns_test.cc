// Smoke test of scripts/reproduce.sh on a tiny grid (SAC x plain/Bayes x FetchReach x 1 seed x
// 4 episodes, 2 test episodes) in a private network namespace: results/table2.md holds the row
// beside the paper's numbers, the figures are PNG files, the archive (--archive) reports the
// same table as the runs, and a second call skips finished runs.
// A run stopped midway (its bdrl-launch sent SIGTERM after a checkpoint) is resumed by the next
// call from that checkpoint and completes with every episode once.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <signal.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "bdrl/episode_summary_t.hpp"
#include "common/clock.h"
#include "common/lcm_bus.h"
#include "support/child_process.h"
#include "support/handle_until.h"
#include "support/launched_run.h"
#include "support/read_file.h"

namespace bdrl {
namespace {

using bdrl::testing::ReadFile;

TEST(ReproduceNetns, TinyGridWritesTableAndFigures) {
  BDRL_SKIP_WITHOUT_NETNS();
  const std::string dir = ::testing::TempDir() + "/reproduce_netns";
  std::filesystem::remove_all(dir);
  const std::string cmd = std::string("BDRL_BUILD_DIR=" BDRL_BINARY_DIR " " BDRL_SOURCE_DIR
                                      "/scripts/reproduce.sh --no-build --algos sac --tasks "
                                      "FetchReach --seeds 1 --episodes 4 --eval-episodes 2 "
                                      "--set eval_episodes=2 --set eval_every=0 --out ") +
                          dir + "/runs --results " + dir + "/results --archive " + dir +
                          "/archive > " + dir + ".out 2>&1";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0) << ReadFile(dir + ".out");
  const std::string table = ReadFile(dir + "/results/table2.md");
  EXPECT_NE(table.find("| FetchReach |"), std::string::npos) << table;
  EXPECT_NE(table.find("paper -5.84±1.04"), std::string::npos);
  EXPECT_NE(table.find("Deterministic success"), std::string::npos);
  // The deterministic return table shows the run's final evaluation return, to 2 decimals.
  const std::string summary = ReadFile(dir + "/runs/FetchReach__sac__1/summary.json");
  const size_t key = summary.find("\"eval_return\": ");
  ASSERT_NE(key, std::string::npos) << summary;
  char want[32];
  std::snprintf(want, sizeof(want), "| %.2f (1 seed) |", std::stod(summary.substr(key + 15)));
  const size_t section = table.find("## Return, deterministic");
  ASSERT_NE(section, std::string::npos) << table;
  EXPECT_NE(table.find(want, section), std::string::npos) << want << "\n" << table;
  for (const char* png : {"fig4_FetchReach_sac.png", "fig5_success.png"}) {
    const std::string bytes = ReadFile(dir + "/results/" + png);
    ASSERT_GE(bytes.size(), 8u) << png;
    EXPECT_EQ(bytes.substr(0, 8), "\x89PNG\r\n\x1a\n") << png;
  }
  for (const char* run : {"FetchReach__sac__1", "FetchReach__sac_bayes__1"}) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/runs/" + run + "/summary.json")) << run;
    EXPECT_TRUE(std::filesystem::exists(dir + "/runs/" + run + "/episodes.csv")) << run;
    EXPECT_TRUE(std::filesystem::exists(dir + "/runs/" + run + ".log")) << run;
  }
  // The archive (--archive) is all the report needs: its report is the runs' report.
  const std::string again =
      std::string("python3 " BDRL_SOURCE_DIR "/scripts/reproduce_report.py --runs ") + dir +
      "/archive --eval-episodes 2 --results " + dir + "/from_archive > " + dir +
      ".archive.out 2>&1";
  ASSERT_EQ(std::system(again.c_str()), 0) << ReadFile(dir + ".archive.out");
  EXPECT_EQ(ReadFile(dir + "/from_archive/table2.md"), table);
  EXPECT_EQ(ReadFile(dir + "/archive/FetchReach__sac__1/summary.json"), summary);
  // Resumes: everything is finished, so nothing runs again.
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_NE(ReadFile(dir + ".out").find("2 runs (2 finished already)"), std::string::npos);
}

// The pid of the bdrl-launch whose command line holds `marker` (this test's output folder, so
// that no other run on the machine is touched); -1 when there is none.
int LauncherPid(const std::string& marker) {
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmdline = ReadFile(entry.path().string() + "/cmdline");
    for (char& c : cmdline) {
      if (c == '\0') c = ' ';
    }
    if (cmdline.find("bdrl-launch ") != std::string::npos &&
        cmdline.find(marker) != std::string::npos && cmdline.find("--eval") == std::string::npos) {
      return std::stoi(name);
    }
  }
  return -1;
}

TEST(ReproduceNetns, AStoppedRunIsResumedFromItsCheckpointByTheNextCall) {
  BDRL_SKIP_WITHOUT_NETNS();
  const std::string dir = ::testing::TempDir() + "/reproduce_resume";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string runs = dir + "/runs", run = runs + "/FetchReach__sac__1";
  // The grid's one run talks on port 7911 (BDRL_PORT_BASE), where this test listens.
  const std::string cmd =
      std::string("BDRL_PORT_BASE=7911 BDRL_BUILD_DIR=" BDRL_BINARY_DIR " " BDRL_SOURCE_DIR
                  "/scripts/reproduce.sh --no-build --algos sac --variants "
                  "plain --tasks FetchReach --seeds 1 --episodes 60 "
                  "--eval-episodes 2 --set eval_episodes=2 --set eval_every=0 "
                  "--set checkpoint_every=10 --set updates_per_step=0.3 "
                  "--out ") +
      runs + " --results " + dir + "/results";
  LcmBus bus("udpm://239.255.76.67:7911?ttl=0&recv_buf_size=4194304");
  int64_t episode = -1;
  bus.Subscribe<episode_summary_t>(
      "AGENT_EPISODE",
      [&](const std::string&, const episode_summary_t& e) {
        if (!e.evaluation) episode = std::max(episode, e.episode);
      },
      nullptr, 1000);
  int first_status = 0;
  {
    testing::ChildProcess first({"/bin/bash", "-c", cmd + " > " + dir + "/first.out 2>&1"});
    // Past the checkpoint at 10, then the run's launcher stopped as by a user's Ctrl-C.
    ASSERT_TRUE(testing::HandleUntil(
        bus, [&] { return episode >= 14 || !first.running(); }, 300.0));
    ASSERT_TRUE(first.running()) << ReadFile(dir + "/first.out");
    ASSERT_TRUE(std::filesystem::exists(run + "/checkpoint.bnn"));
    const int launcher = LauncherPid(runs);
    ASSERT_GT(launcher, 0) << "no bdrl-launch of this test's grid";
    ASSERT_EQ(kill(launcher, SIGTERM), 0);
    ASSERT_TRUE(testing::HandleUntil(
        bus, [&] { return !first.running(); }, 300.0));
    ASSERT_TRUE(first.WaitExit(0.0, &first_status));
  }
  EXPECT_FALSE(std::filesystem::exists(run + "/summary.json"));
  EXPECT_NE(ReadFile(dir + "/first.out").find("FAILED FetchReach__sac__1"), std::string::npos)
      << ReadFile(dir + "/first.out");
  // The unfinished run is the call's failure: exit status 1, with the count.
  EXPECT_TRUE(WIFEXITED(first_status) && WEXITSTATUS(first_status) == 1)
      << "status " << first_status << "\n"
      << ReadFile(dir + "/first.out");
  EXPECT_NE(ReadFile(dir + "/first.out").find("1 of 1 runs or their tests did not finish"),
            std::string::npos);
  const int status = std::system((cmd + " > " + dir + "/second.out 2>&1").c_str());
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0) << ReadFile(dir + "/second.out");
  EXPECT_NE(ReadFile(runs + "/FetchReach__sac__1.log")
                .find("resuming FetchReach__sac__1 from its checkpoint"),
            std::string::npos);
  // Resumed, not restarted: the stopped agent's rows past its checkpoint are the abandoned ones.
  EXPECT_TRUE(std::filesystem::exists(run + "/abandoned_episodes.csv"));
  testing::LaunchedRun check(runs, "FetchReach__sac__1", /*keep=*/true);
  check.ExpectEveryEpisodeOnce(60, 2, 50, 60 + 2 + 1);
  EXPECT_TRUE(std::filesystem::exists(runs + "/FetchReach__sac__1__eval2/episodes.csv"));
}

}  // namespace
}  // namespace bdrl
