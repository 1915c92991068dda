// Smoke test of scripts/reproduce.sh on a tiny grid (SAC x plain/Bayes x FetchReach x 1 seed x
// 4 episodes, 2 test episodes) in a private network namespace: results/table2.md holds the row
// beside the paper's numbers, the figures are PNG files, and a second call skips finished runs.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "support/child_process.h"

namespace bdrl {
namespace {

std::string Read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(ReproduceNetns, TinyGridWritesTableAndFigures) {
  BDRL_SKIP_WITHOUT_NETNS();
  const std::string dir = ::testing::TempDir() + "/reproduce_netns";
  std::filesystem::remove_all(dir);
  const std::string cmd = std::string("BDRL_BUILD_DIR=" BDRL_BINARY_DIR " " BDRL_SOURCE_DIR
                                      "/scripts/reproduce.sh --no-build --algos sac --tasks "
                                      "FetchReach --seeds 1 --episodes 4 --eval-episodes 2 "
                                      "--set eval_episodes=2 --set eval_every=0 --out ") +
                          dir + "/runs --results " + dir + "/results > " + dir + ".out 2>&1";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0) << Read(dir + ".out");
  const std::string table = Read(dir + "/results/table2.md");
  EXPECT_NE(table.find("| FetchReach |"), std::string::npos) << table;
  EXPECT_NE(table.find("paper -5.84±1.04"), std::string::npos);
  EXPECT_NE(table.find("Deterministic success"), std::string::npos);
  // The deterministic return table shows the run's final evaluation return, to 2 decimals.
  const std::string summary = Read(dir + "/runs/FetchReach__sac__1/summary.json");
  const size_t key = summary.find("\"eval_return\": ");
  ASSERT_NE(key, std::string::npos) << summary;
  char want[32];
  std::snprintf(want, sizeof(want), "| %.2f (1 seed) |", std::stod(summary.substr(key + 15)));
  const size_t section = table.find("## Return, deterministic");
  ASSERT_NE(section, std::string::npos) << table;
  EXPECT_NE(table.find(want, section), std::string::npos) << want << "\n" << table;
  for (const char* png : {"fig4_FetchReach_sac.png", "fig5_success.png"}) {
    const std::string bytes = Read(dir + "/results/" + png);
    ASSERT_GE(bytes.size(), 8u) << png;
    EXPECT_EQ(bytes.substr(0, 8), "\x89PNG\r\n\x1a\n") << png;
  }
  for (const char* run : {"FetchReach__sac__1", "FetchReach__sac_bayes__1"}) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/runs/" + run + "/summary.json")) << run;
    EXPECT_TRUE(std::filesystem::exists(dir + "/runs/" + run + "/episodes.csv")) << run;
    EXPECT_TRUE(std::filesystem::exists(dir + "/runs/" + run + ".log")) << run;
  }
  // Resumes: everything is finished, so nothing runs again.
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_NE(Read(dir + ".out").find("2 runs (2 finished already)"), std::string::npos);
}

}  // namespace
}  // namespace bdrl
