// Pins training behaviour: a 50-episode SAC + HER FetchReach run and a 20-episode SAC + Bayes
// (lockstep service) FetchReach run under bdrl-launch give the episodes.csv rows recorded in
// tests/data/golden/ (returns, successes and step counts exactly; the Bayes run's uncertainties
// to 1e-5 relative, float printing aside). A change that alters what a seed trains fails here.
// The rows are exact for one compile target, so they are kept per target signature (the
// compiler's resolved -march=native options, tests/data/golden/README.md); a build for a target
// without rows runs both and skips, naming the rows to record.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "support/child_process.h"

namespace bdrl {
namespace {

const std::string kLaunch = BDRL_BINARY_DIR "/launcher/bdrl-launch";
const std::string kConfig = BDRL_SOURCE_DIR "/configs/sac_her_reach.yaml";
const std::string kGolden = BDRL_SOURCE_DIR "/tests/data/golden/" BDRL_TARGET_SIGNATURE "/";

using Table = std::vector<std::vector<std::string>>;

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream s(line);
  std::string cell;
  while (std::getline(s, cell, ',')) out.push_back(cell);
  return out;
}

// The rows of `path` restricted to `columns` (named by the header), sorted: the logger writes
// rows in arrival order, which may interleave envs differently without any change in behaviour.
Table ReadColumns(const std::string& path, const std::vector<std::string>& columns) {
  std::ifstream in(path);
  std::string line;
  EXPECT_TRUE(std::getline(in, line)) << path;
  const auto header = SplitCsv(line);
  std::vector<size_t> index;
  for (const auto& c : columns) {
    const auto it = std::find(header.begin(), header.end(), c);
    EXPECT_NE(it, header.end()) << "no column " << c << " in " << path;
    index.push_back(it == header.end() ? 0 : static_cast<size_t>(it - header.begin()));
  }
  Table rows;
  while (std::getline(in, line)) {
    const auto cells = SplitCsv(line);
    std::vector<std::string> row;
    for (size_t i : index) row.push_back(i < cells.size() ? cells[i] : "");
    rows.push_back(row);
  }
  std::sort(rows.begin(), rows.end());
  return rows;
}

class GoldenRunNetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    BDRL_SKIP_WITHOUT_NETNS();
    runs_ = ::testing::TempDir() + "/golden_runs";
  }

  // Runs bdrl-launch to the end and returns the run folder.
  std::string Run(const std::string& name, const std::vector<std::string>& extra) {
    std::filesystem::remove_all(runs_ + "/" + name);  // each run's folder stays for a skip's copy
    std::vector<std::string> argv{
        kLaunch,    "--no-dashboard", "--no-render", "--run-name",       name,
        "--config", kConfig,          "--set",       "runs_dir=" + runs_};
    argv.insert(argv.end(), extra.begin(), extra.end());
    testing::ChildProcess launch(argv);
    int status = -1;
    EXPECT_TRUE(launch.WaitExit(240.0, &status)) << name << " did not finish in 240 s";
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << name << " status " << status;
    return runs_ + "/" + name;
  }

  // Integer columns equal, float columns within `rel` (relative, absolute below 1e-6).
  void ExpectSame(const std::string& golden, const std::string& run_dir,
                  const std::vector<std::string>& columns, size_t first_float, double rel) {
    if (!std::filesystem::exists(kGolden + golden)) {
      GTEST_SKIP() << "no golden rows for this build's target " BDRL_TARGET_SIGNATURE " ("
                   << kGolden << golden << "); on the commit before a change, copy " << run_dir
                   << "/episodes.csv there";
    }
    const Table want = ReadColumns(kGolden + golden, columns);
    const Table got = ReadColumns(run_dir + "/episodes.csv", columns);
    ASSERT_EQ(got.size(), want.size()) << "episodes.csv rows";
    for (size_t r = 0; r < want.size(); ++r) {
      for (size_t c = 0; c < columns.size(); ++c) {
        if (c < first_float) {
          EXPECT_EQ(got[r][c], want[r][c]) << "row " << r << " column " << columns[c];
        } else {
          const double w = std::stod(want[r][c]), g = std::stod(got[r][c]);
          EXPECT_NEAR(g, w, std::max(1e-6, rel * std::fabs(w)))
              << "row " << r << " column " << columns[c];
        }
      }
    }
  }

  std::string runs_;
};

const std::vector<std::string> kColumns{"evaluation",
                                        "episode",
                                        "env_id",
                                        "episode_return",
                                        "success",
                                        "length",
                                        "env_steps",
                                        "mean_u_model",
                                        "mean_u_aleatoric",
                                        "mean_u_reward",
                                        "bayes_action_fraction"};

TEST_F(GoldenRunNetnsTest, SacHerReachFiftyEpisodes) {
  const std::string dir = Run("golden_sac", {"--episodes", "50"});
  ExpectSame("reach_sac_episodes.csv", dir, kColumns, 7, 0.0);
}

TEST_F(GoldenRunNetnsTest, SacBayesLockstepReachTwentyEpisodes) {
  const std::string dir = Run(
      "golden_bayes", {"--episodes", "20", "--bayes", "true", "--set", "bayes_mechanism=selector"});
  ExpectSame("reach_bayes_episodes.csv", dir, kColumns, 7, 1e-5);
}

}  // namespace
}  // namespace bdrl
