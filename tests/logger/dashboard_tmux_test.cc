// The real bdrl-dashboard on a log file inside a private tmux: the screen shows the services,
// the episode count and the return; a resize redraws wider; 'r' switches run; 'q' quits with 0.
#include <gtest/gtest.h>

#include <fstream>

#include "logger/event_log.h"
#include "logger/run_filter.h"
#include "tests/logger/messages.h"
#include "tests/logger/temp_dir.h"
#include "tests/logger/tmux.h"

namespace bdrl::logger {
namespace {

using testing::Encode;

const std::string kDashboard = BDRL_BINARY_DIR "/logger/bdrl-dashboard";

template <typename Msg>
void Put(EventLogWriter& log, int64_t utime, const std::string& channel, const Msg& msg) {
  const auto bytes = Encode(msg);
  log.Write(utime, channel, bytes.data(), bytes.size());
}

// Two runs: "alpha" with 42 episodes and two services, "beta" with 3 episodes.
std::string WriteRunLog(const testing::TempDir& dir) {
  EventLogWriter log(dir / "log.lcmlog");
  int64_t t = 1700000000000000;
  for (int i = 0; i < 42; ++i) {
    t += 100000;
    Put(log, t, "HEARTBEAT",
        testing::Beat("bdrl-sim", "FetchPush envs 0-3", "", i, {{"bad_action", 2}}));
    Put(log, t, "HEARTBEAT", testing::Beat("bdrl-agent", "sac", "alpha", i));
    Put(log, t, kEpisodeChannel, testing::Episode("alpha", i));
  }
  for (int i = 0; i < 3; ++i) Put(log, t, kEpisodeChannel, testing::Episode("beta", i));
  log.Flush(0);
  return log.current_path();
}

TEST(DashboardTmuxTest, ShowsLogQuitsAndResizes) {
  if (testing::Shell("command -v tmux").empty()) GTEST_SKIP() << "tmux is not installed";
  testing::TempDir dir;
  const std::string log = WriteRunLog(dir);
  const std::string status_file = dir / "status";
  testing::TmuxSession tmux(
      kDashboard + " --log " + log + " --target-episodes 100; echo $? > " + status_file, 80, 24);
  std::string screen = tmux.WaitForTexts(
      {"bdrl-sim", "bdrl-agent", "episode 42", "bad_action=2", "ETA 0:00:29"}, 10.0);
  EXPECT_NE(screen.find("bdrl-sim"), std::string::npos) << screen;
  EXPECT_NE(screen.find("bdrl-agent"), std::string::npos) << screen;
  EXPECT_NE(screen.find("run 1/2 alpha"), std::string::npos) << screen;
  EXPECT_NE(screen.find("episode 42"), std::string::npos) << screen;
  EXPECT_NE(screen.find("return -9.00"), std::string::npos) << screen;  // episode 41
  EXPECT_NE(screen.find("bad_action=2"), std::string::npos) << screen;
  EXPECT_NE(screen.find("ETA 0:00:29"), std::string::npos) << screen;  // 58 more at 0.5 s
  // At 80 columns the key hint and whole instance names still fit.
  EXPECT_NE(screen.find("q quit, r/Tab run"), std::string::npos) << screen;
  EXPECT_NE(screen.find("FetchPush envs 0-3 "), std::string::npos) << screen;

  tmux.Resize(120, 40);
  screen = tmux.WaitForScreen(
      [](const std::string& s) {
        return testing::LongestLine(s) > 80 && s.find("moving average of") != std::string::npos;
      },
      10.0);
  EXPECT_NE(screen.find("alpha: return, moving average of 20 (*)"), std::string::npos) << screen;
  EXPECT_NE(screen.find("q quit, r/Tab run"), std::string::npos) << screen;
  EXPECT_NE(screen.find("FetchPush envs 0-3 "), std::string::npos) << screen;

  tmux.SendKeys("r");
  screen = tmux.WaitForTexts({"run 2/2 beta", "episode 3 "}, 10.0);
  EXPECT_NE(screen.find("episode 3 "), std::string::npos) << screen;

  tmux.SendKeys("q");
  ASSERT_TRUE(tmux.WaitForExit(10.0)) << "bdrl-dashboard did not quit on 'q'";
  std::ifstream status(status_file);
  int code = -1;
  status >> code;
  EXPECT_EQ(code, 0);
}

TEST(DashboardTmuxTest, DumpPrintsOneScreenWithoutATerminal) {
  testing::TempDir dir;
  const std::string log = WriteRunLog(dir);
  int status = 0;
  const std::string screen = testing::Shell(
      kDashboard + " --dump --log " + dir / "log.lcmlog" + " --run-id beta", &status);
  EXPECT_EQ(status, 0);
  EXPECT_NE(screen.find("run 1/1 beta"), std::string::npos) << screen;
  EXPECT_NE(screen.find("episode 3 "), std::string::npos) << screen;
  EXPECT_NE(screen.find("bdrl-sim"), std::string::npos) << screen;    // shared service
  EXPECT_EQ(screen.find("bdrl-agent"), std::string::npos) << screen;  // alpha's
}

}  // namespace
}  // namespace bdrl::logger
