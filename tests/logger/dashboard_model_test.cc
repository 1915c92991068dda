// DashboardModel driven directly with an injected clock: the health table, staleness after 3
// missed beats, error sums, the moving average, last-100 success, ETA, run switching, and the
// text layout at 80x24 and on a bigger screen.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>

#include "logger/dashboard_layout.h"
#include "logger/dashboard_model.h"
#include "logger/run_filter.h"
#include "tests/logger/messages.h"

namespace bdrl::logger {
namespace {

using testing::Beat;
using testing::Episode;
using testing::Evaluation;
using testing::Training;
using testing::Video;

std::string Screen(const std::vector<ScreenLine>& lines) {
  std::string text;
  for (const auto& line : lines) text += line.text + "\n";
  return text;
}

TEST(DashboardModelTest, HeartbeatsMakeTheHealthTableWithErrorSums) {
  DashboardModel model;
  model.OnHeartbeat(Beat("bdrl-sim", "envs 0-3", "", 0,
                         {{"steps", 1000},
                          {"decode_error", 2},
                          {"bad_action", 3},
                          {"stale_seq", 1},
                          {"duplicates", 9}}),
                    10.0);
  model.OnHeartbeat(Beat("bdrl-agent", "main", "", 0, {{"timeouts", 4}, {"episodes", 5}}), 10.0);
  const auto rows = model.Services(10.5);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].service, "bdrl-agent");  // sorted by service name
  EXPECT_EQ(rows[0].errors, 4);
  EXPECT_EQ(rows[1].service, "bdrl-sim");
  EXPECT_EQ(rows[1].instance, "envs 0-3");
  EXPECT_EQ(rows[1].errors, 6);
  EXPECT_EQ(rows[1].nonzero_errors.size(), 3u);
  EXPECT_DOUBLE_EQ(rows[1].rate_hz, 400.0);
  EXPECT_DOUBLE_EQ(rows[1].age_s, 0.5);
  EXPECT_FALSE(rows[1].stale);
  EXPECT_TRUE(IsErrorCounter("oversized"));
  EXPECT_TRUE(IsErrorCounter("not_reset"));
  EXPECT_FALSE(IsErrorCounter("resets"));
}

TEST(DashboardModelTest, ErrorSumsOfForgedCountersSaturateInsteadOfOverflowing) {
  DashboardModel model;
  const int64_t big = std::numeric_limits<int64_t>::max() - 5;
  model.OnHeartbeat(Beat("bdrl-sim", "main", "", 0,
                         {{"decode_error", big}, {"bad_action", big}, {"stale_seq", -7}}),
                    1.0);
  const auto rows = model.Services(1.0);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].errors, std::numeric_limits<int64_t>::max());
  model.OnHeartbeat(Beat("bdrl-sim", "main", "", 0, {{"decode_error", 2}, {"stale_seq", -7}}), 2.0);
  EXPECT_EQ(model.Services(2.0)[0].errors, 2);  // a negative counter adds nothing
}

TEST(DashboardModelTest, ANewPidOnARowCountsAsARestart) {
  DashboardModel model;
  auto beat = Beat("bdrl-uncertainty", "state_dim 13", "run", 0);
  beat.pid = 100;
  model.OnHeartbeat(beat, 1.0);
  model.OnHeartbeat(beat, 2.0);
  EXPECT_EQ(model.Services(2.0)[0].restarts, 0);
  beat.pid = 200;  // killed and started again
  model.OnHeartbeat(beat, 5.0);
  model.OnHeartbeat(beat, 6.0);
  EXPECT_EQ(model.Services(6.0)[0].restarts, 1);
  EXPECT_EQ(model.Services(6.0)[0].pid, 200);
  beat.pid = 300;
  model.OnHeartbeat(beat, 9.0);
  EXPECT_EQ(model.Services(9.0)[0].restarts, 2);
  const std::string text = Screen(LayoutDashboard(model, 9.0, 80, 24, "log test"));
  EXPECT_NE(text.find("restarts=2"), std::string::npos) << text;
}

TEST(DashboardModelTest, StaleAfterThreeMissedBeats) {
  DashboardModel model;
  auto beat = Beat("bdrl-sim", "a", "", 0);
  beat.period_s = 2.0;
  model.OnHeartbeat(beat, 100.0);
  EXPECT_FALSE(model.Services(105.9)[0].stale);
  EXPECT_TRUE(model.Services(106.1)[0].stale);
  model.OnHeartbeat(beat, 106.2);  // it is back
  EXPECT_FALSE(model.Services(106.3)[0].stale);
  beat.state = heartbeat_t::STATE_STOPPED;
  model.OnHeartbeat(beat, 107.0);
  EXPECT_FALSE(model.Services(200.0)[0].stale);  // a clean exit is not stale
}

TEST(DashboardModelTest, MovingAverageAndLastHundredSuccess) {
  DashboardOptions options;
  options.moving_average_window = 10;
  DashboardModel model(options);
  for (int i = 0; i < 150; ++i) {
    // Episodes 0..99 fail, 100..149 succeed: the last 100 hold 50 successes.
    auto e = Episode("run", i);
    e.success = i >= 100;
    model.OnEpisode(e);
  }
  const RunState* run = model.current_run();
  ASSERT_NE(run, nullptr);
  EXPECT_EQ(run->episodes, 150);
  EXPECT_DOUBLE_EQ(*model.SuccessRate(*run), 0.5);
  EXPECT_DOUBLE_EQ(model.SmoothedReturn(*run), 0.0);  // episodes >= 50 return 0
  const auto average = MovingAverage({1, 2, 3, 4, 5, 6}, 3);
  EXPECT_EQ(average, (std::vector<double>{1, 1.5, 2, 3, 4, 5}));
  EXPECT_DOUBLE_EQ(TrailingMean({1, 2, 3, 4}, 2), 3.5);
  EXPECT_DOUBLE_EQ(TrailingMean({1, 2}, 5), 1.5);
}

// The agent re-sends a record the logger lacks on AGENT_EPISODE itself: the dashboard, which
// hears both copies, counts it once.
TEST(DashboardModelTest, ReSentRecordsAreCountedOnce) {
  DashboardModel model;
  for (int i = 0; i < 4; ++i) {
    auto e = Episode("run", i);
    e.record = i;
    e.timeline = 1700000000000000;
    model.OnEpisode(e);
    if (i == 2) model.OnEpisode(e);
  }
  EXPECT_EQ(model.current_run()->returns.size(), 4u);
}

TEST(DashboardModelTest, RunInfoEtaLossesVideoAndEvaluationEpisodes) {
  DashboardOptions options;
  options.target_episodes = 40;
  DashboardModel model(options);
  for (int i = 0; i < 10; ++i) model.OnEpisode(Episode("run", i));
  auto evaluation = Episode("run", 3);
  evaluation.evaluation = true;
  model.OnEpisode(evaluation);
  const RunState& run = *model.current_run();
  EXPECT_EQ(run.returns.size(), 10u);  // evaluation episodes are not on the training curve
  EXPECT_EQ(run.task, "FetchPush");
  EXPECT_EQ(run.env_steps, 500);
  EXPECT_DOUBLE_EQ(model.EnvStepsPerSecond(run), 100.0);  // 500 steps in 5 s
  EXPECT_DOUBLE_EQ(*model.EtaSeconds(run, 0.0), 15.0);    // 30 more at 0.5 s each
  model.OnTraining(kAgentTrainChannel, testing::Training("run", "agent", 10));
  model.OnTraining(kBayesTrainChannel, testing::Training("run", "uncertainty", 10));
  model.OnVideo(testing::Video("run", 8, "/runs/run/videos/ep8.mp4"));
  model.OnEvaluation(testing::Evaluation("run", 10));
  EXPECT_DOUBLE_EQ(model.EnvStepsPerSecond(run), 321.0);  // the agent's own figure
  EXPECT_DOUBLE_EQ(run.bayes_train->bayes_action_loss, 0.75);
  EXPECT_EQ(run.last_video->path, "/runs/run/videos/ep8.mp4");
  DashboardModel unknown_target;
  unknown_target.OnEpisode(Episode("run", 0));
  EXPECT_FALSE(unknown_target.EtaSeconds(*unknown_target.current_run(), 0.0));
}

// A 30 s stall (the lockstep core stopped): no episode comes, the agent still beats. The
// elapsed time and the ETA go on, and the episode line says how long no episode has come; once
// the agent has stopped the run's time is its last episode's.
TEST(DashboardModelTest, AStallKeepsTheClockGoingAndSaysSo) {
  DashboardOptions options;
  options.target_episodes = 40;
  DashboardModel model(options);
  model.OnHeartbeat(Beat("bdrl-agent", "FetchPush sac", "run", 0), 0.0);
  for (int i = 0; i < 10; ++i) model.OnEpisode(Episode("run", i), 0.5 * (i + 1));  // to 5 s
  const RunState& run = *model.current_run();
  EXPECT_DOUBLE_EQ(*model.SilenceSeconds(run, 5.0), 0.0);
  model.OnHeartbeat(Beat("bdrl-agent", "FetchPush sac", "run", 30), 35.0);
  EXPECT_DOUBLE_EQ(*model.SilenceSeconds(run, 35.0), 30.0);
  EXPECT_DOUBLE_EQ(model.ElapsedSeconds(run, 35.0), 35.0);
  EXPECT_DOUBLE_EQ(*model.EtaSeconds(run, 35.0), 105.0);  // 30 more at 3.5 s each so far
  bool said = false;
  for (const auto& line : LayoutDashboard(model, 35.0, 120, 40, "udpm")) {
    if (line.text.find("elapsed 0:00:35") != std::string::npos &&
        line.text.find("no episode for 0:00:30") != std::string::npos) {
      said = true;
    }
  }
  EXPECT_TRUE(said);
  for (const auto& line : LayoutDashboard(model, 7.0, 120, 40, "udpm")) {
    EXPECT_EQ(line.text.find("no episode for"), std::string::npos) << "2 s is not a stall";
  }
  auto stopped = Beat("bdrl-agent", "FetchPush sac", "run", 31);
  stopped.state = heartbeat_t::STATE_STOPPED;
  model.OnHeartbeat(stopped, 36.0);
  EXPECT_FALSE(model.SilenceSeconds(run, 100.0));
  EXPECT_DOUBLE_EQ(model.ElapsedSeconds(run, 100.0), 5.0);
}

TEST(DashboardModelTest, RunsSwitchAndServicesFollowTheRun) {
  DashboardModel model;
  model.OnEpisode(Episode("first", 0));
  model.OnHeartbeat(Beat("bdrl-agent", "a", "first", 0), 0.0);
  model.OnHeartbeat(Beat("bdrl-agent", "b", "second", 0), 0.0);
  model.OnHeartbeat(Beat("bdrl-sim", "shared", "", 0), 0.0);
  ASSERT_EQ(model.run_ids(), (std::vector<std::string>{"first", "second"}));
  EXPECT_EQ(model.current_run()->run_id, "first");
  EXPECT_EQ(model.Services(0.0).size(), 2u);  // its agent and the shared sim
  model.SelectNextRun();
  EXPECT_EQ(model.current_run()->run_id, "second");
  EXPECT_EQ(model.Services(0.0)[0].instance, "b");
  model.SelectNextRun();
  EXPECT_EQ(model.current_run()->run_id, "first");
  EXPECT_TRUE(model.SelectRun("second"));
  EXPECT_FALSE(model.SelectRun("third"));

  DashboardOptions filtered;
  filtered.run_filter = "second";
  DashboardModel only(filtered);
  only.OnEpisode(Episode("first", 0));
  only.OnEpisode(Episode("second", 0));
  EXPECT_EQ(only.run_ids(), (std::vector<std::string>{"second"}));
}

TEST(DashboardModelTest, FeedDecodesByChannelAndCountsBadBytes) {
  DashboardModel model;
  const auto bytes = testing::Encode(Episode("run", 4));
  EXPECT_TRUE(model.Feed(kEpisodeChannel, bytes.data(), bytes.size(), 0.0));
  const auto beat = testing::Encode(Beat("bdrl-sim", "a", "", 0));
  EXPECT_TRUE(model.Feed("HEARTBEAT", beat.data(), beat.size(), 0.0));
  EXPECT_FALSE(model.Feed(kEvalChannel, bytes.data(), bytes.size(), 0.0));  // wrong type
  EXPECT_TRUE(model.Feed("SIM_STATE", bytes.data(), bytes.size(), 0.0));    // not shown
  EXPECT_EQ(model.decode_errors(), 1);
  EXPECT_EQ(model.current_run()->episodes, 5);
  EXPECT_EQ(model.Services(0.0).size(), 1u);
  // A heartbeat whose first string length is INT32_MIN is counted, never decoded.
  auto hostile = beat;
  hostile[16] = 0x80;
  hostile[17] = hostile[18] = hostile[19] = 0;
  EXPECT_FALSE(model.Feed("HEARTBEAT", hostile.data(), hostile.size(), 0.0));
  EXPECT_EQ(model.decode_errors(), 2);
}

TEST(DashboardLayoutTest, FitsEightyByTwentyFourAndGrowsWithTheTerminal) {
  DashboardModel model;
  for (int i = 0; i < 300; ++i) model.OnEpisode(Episode("FetchPush__sac__7__1", i));
  for (int s = 0; s < 5; ++s) {
    model.OnHeartbeat(Beat("bdrl-sim", "envs " + std::to_string(s), "", 0, {{"bad_action", s}}),
                      0.0);
  }
  const auto small = LayoutDashboard(model, 1.0, 80, 24, "log test");
  EXPECT_LE(small.size(), 24u);
  for (const auto& line : small) EXPECT_LE(line.text.size(), 80u) << line.text;
  const std::string text = Screen(small);
  EXPECT_NE(text.find("episode 300"), std::string::npos) << text;
  EXPECT_NE(text.find("bdrl-sim"), std::string::npos) << text;
  EXPECT_NE(text.find("bad_action=4"), std::string::npos) << text;
  EXPECT_NE(text.find("success100 50%"), std::string::npos) << text;
  EXPECT_NE(text.find("moving average of"), std::string::npos);  // 5 service rows leave room

  for (int s = 5; s < 12; ++s) model.OnHeartbeat(Beat("bdrl-x", std::to_string(s), "", 0), 0.0);
  const std::string crowded = Screen(LayoutDashboard(model, 1.0, 80, 24, "log test"));
  EXPECT_EQ(crowded.find("moving average of"), std::string::npos) << crowded;  // no room left
  EXPECT_NE(crowded.find("bdrl-x           9"), std::string::npos) << crowded;

  const auto big = LayoutDashboard(model, 1.0, 160, 50, "log test");
  EXPECT_LE(big.size(), 50u);
  EXPECT_GT(big.size(), small.size());
  EXPECT_NE(Screen(big).find("moving average of"), std::string::npos) << Screen(big);
  const auto tiny = LayoutDashboard(model, 1.0, 40, 8, "log test");
  EXPECT_LE(tiny.size(), 8u);
}

// What a person reads at 80 and 120 columns: the key hint and the source's ends in the header,
// an ETA placeholder without a target, the video by its place in the run folder, whole instance
// names where they fit (cut in the middle where not), B_phi's losses named as losses, and the
// evaluations as points on the titled plot.
TEST(DashboardLayoutTest, ReadsRightAtEightyAndOneHundredTwentyColumns) {
  const std::string run = "FetchReach__sac_bayes__1__20261218T021500";
  DashboardModel model;
  for (int i = 0; i < 200; ++i) model.OnEpisode(Episode(run, i));
  model.OnEvaluation(Evaluation(run, 100));
  model.OnEvaluation(Evaluation(run, 200));
  model.OnTraining("BAYES_TRAIN", Training(run, "uncertainty", 200));
  model.OnVideo(Video(run, 200, "/home/user/bdrl/runs/" + run + "/videos/eval002_ep01.mp4"));
  model.OnHeartbeat(Beat("bdrl-sim", "FetchReach envs 0-1", run, 0), 0.0);
  model.OnHeartbeat(Beat("bdrl-logger", run, run, 0), 0.0);
  const std::string source = "live udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";
  for (const int width : {80, 120}) {
    const auto lines = LayoutDashboard(model, 1.0, width, width == 80 ? 24 : 40, source);
    const std::string text = Screen(lines);
    for (const auto& line : lines) EXPECT_LE(line.text.size(), static_cast<size_t>(width));
    EXPECT_NE(lines[0].text.find("q quit, r/Tab run"), std::string::npos) << lines[0].text;
    EXPECT_EQ(lines[0].text.back(), ']') << lines[0].text;     // the source's end is kept
    EXPECT_NE(text.find("ETA -"), std::string::npos) << text;  // no target episodes given
    EXPECT_NE(text.find("video ep 200: " + run.substr(0, 10)), std::string::npos) << text;
    EXPECT_NE(text.find("eval002_ep01.mp4"), std::string::npos) << text;
    EXPECT_NE(text.find("B_phi NLL 0.75 CE"), std::string::npos) << text;
    EXPECT_NE(text.find("FetchReach envs 0-1 "), std::string::npos) << text;  // whole
    EXPECT_NE(text.find(": return, moving average of 20 (*), evaluations (o), 200 episodes"),
              std::string::npos)
        << text;
    // The two evaluations (mean return -20, above every training return) as points.
    size_t marks = 0;
    for (const auto& line : lines) {
      if (line.text.find('|') != std::string::npos &&
          line.text.find("SERVICE") == std::string::npos) {
        marks += static_cast<size_t>(std::count(line.text.begin(), line.text.end(), 'o'));
      }
    }
    EXPECT_GE(marks, 2u) << text;
  }
  // At 80 columns the logger's instance (the run name, 41 characters) is cut in the middle; at
  // 120 it is whole.
  EXPECT_NE(Screen(LayoutDashboard(model, 1.0, 80, 24, source)).find("FetchReach~"),
            std::string::npos);
  EXPECT_NE(Screen(LayoutDashboard(model, 1.0, 120, 40, source)).find(run + " "),
            std::string::npos);
}

TEST(DashboardLayoutTest, SparklineAndPlotScaleToWidth) {
  EXPECT_EQ(Sparkline({0, 1, 2, 3, 4, 5, 6, 7, 8, 9}, 10), " .:-=+*#%@");
  EXPECT_EQ(Sparkline(std::vector<double>(100, 1.0), 20).size(), 20u);
  EXPECT_EQ(Sparkline({}, 20), "");
  const auto plot = AsciiPlot({0, 10}, 20, 5);
  ASSERT_EQ(plot.size(), 5u);
  EXPECT_EQ(plot[0].substr(0, 9), "      10|");
  EXPECT_EQ(plot[0][10], '*');  // the high point at the top, second column
  EXPECT_EQ(plot[4][9], '*');   // the low point at the bottom, first column
  EXPECT_EQ(FormatDuration(3725), "1:02:05");
}

}  // namespace
}  // namespace bdrl::logger
