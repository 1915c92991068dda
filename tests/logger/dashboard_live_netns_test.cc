// The real bdrl-dashboard on live LCM traffic, in a private tmux inside the test's network
// namespace: it shows published heartbeats and episodes, survives terminal resizes (SIGWINCH
// interrupts its poll) and quits on 'q'.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>

#include "common/clock.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "logger/run_filter.h"
#include "support/child_process.h"
#include "tests/logger/messages.h"
#include "tests/logger/temp_dir.h"
#include "tests/logger/tmux.h"

namespace bdrl::logger {
namespace {

const std::string kDashboard = BDRL_BINARY_DIR "/logger/bdrl-dashboard";

TEST(DashboardLiveNetnsTest, ShowsLiveTrafficSurvivesResizeAndQuits) {
  BDRL_SKIP_WITHOUT_NETNS();
  if (testing::Shell("command -v tmux").empty()) GTEST_SKIP() << "tmux is not installed";
  LcmBus bus;
  testing::TempDir dir;
  const std::string status_file = dir / "status";
  testing::TmuxSession tmux(kDashboard + "; echo $? > " + status_file, 80, 24);
  int64_t seq = 0;
  int episodes = 0;
  // Publish until the screen shows all of `texts` (a capture may catch a redraw half done).
  auto publish_until = [&](const std::vector<std::string>& texts, double timeout_s) {
    return tmux.WaitForScreen(
        [&](const std::string& screen) {
          bool all = true;
          for (const auto& text : texts) all = all && screen.find(text) != std::string::npos;
          if (all) return true;
          bus.Publish(kHeartbeatChannel, testing::Beat("bdrl-sim", "live envs", "", seq++));
          bus.Publish(kEpisodeChannel, testing::Episode("live-run", episodes++));
          return false;
        },
        timeout_s);
  };
  std::string screen = publish_until({"live envs", "live-run"}, 20.0);
  ASSERT_NE(screen.find("live envs"), std::string::npos) << screen;
  EXPECT_NE(screen.find("live-run"), std::string::npos) << screen;
  EXPECT_NE(screen.find("[live udpm://"), std::string::npos) << screen;

  for (int size = 0; size < 3; ++size) tmux.Resize(90 + 10 * size, 30 + size);
  // Still updating at the new size: a wide line, the service row, and newer episodes.
  const int before = episodes;
  screen = tmux.WaitForScreen(
      [&](const std::string& s) {
        bus.Publish(kHeartbeatChannel, testing::Beat("bdrl-sim", "live envs", "", seq++));
        bus.Publish(kEpisodeChannel, testing::Episode("live-run", episodes++));
        std::smatch match;
        return s.find("live envs") != std::string::npos && testing::LongestLine(s) > 100 &&
               std::regex_search(s, match, std::regex("episode ([0-9]+) ")) &&
               std::stoi(match[1]) > before + 2;
      },
      20.0);
  EXPECT_TRUE(tmux.Alive()) << "bdrl-dashboard exited on a resize";
  EXPECT_NE(screen.find("live envs"), std::string::npos) << screen;
  EXPECT_GT(testing::LongestLine(screen), 100u) << screen;  // drawn 110 wide

  tmux.SendKeys("q");
  ASSERT_TRUE(tmux.WaitForExit(10.0));
  std::ifstream status(status_file);
  int code = -1;
  status >> code;
  EXPECT_EQ(code, 0);
}

}  // namespace
}  // namespace bdrl::logger
