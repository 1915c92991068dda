// bdrl-logger and lcm-logplayer as real processes over UDP multicast, inside a private network
// namespace (tests/netns_run.sh): the logger records one run's traffic into a log that LCM's
// reader reads, with CSVs, counters on its heartbeat and a clean SIGINT exit; lcm-logplayer
// replays a written log into a subscriber that feeds the dashboard model.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>

#include "common/clock.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "common/lcm_log.h"
#include "logger/dashboard_model.h"
#include "logger/event_log.h"
#include "logger/run_filter.h"
#include "support/child_process.h"
#include "support/handle_until.h"
#include "support/heartbeat_counter.h"
#include "tests/logger/messages.h"
#include "tests/logger/temp_dir.h"

namespace bdrl::logger {
namespace {

const std::string kLogger = BDRL_BINARY_DIR "/logger/bdrl-logger";
const std::string kLogplayer = "/usr/bin/lcm-logplayer";

size_t CountLines(const std::string& path) {
  std::ifstream in(path);
  size_t lines = 0;
  for (std::string line; std::getline(in, line);) ++lines;
  return lines;
}

class LoggerNetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    BDRL_SKIP_WITHOUT_NETNS();
    bus_ = std::make_unique<LcmBus>();
  }

  template <typename Predicate>
  bool WaitFor(Predicate done, double timeout_s) {
    return bdrl::testing::HandleUntil(*bus_, done, timeout_s);
  }

  std::unique_ptr<LcmBus> bus_;
};

int64_t Counter(const heartbeat_t& b, const std::string& name) {
  return bdrl::testing::HeartbeatCounter(b, name);
}

TEST_F(LoggerNetnsTest, RecordsOneRunWithCsvsCountersAndCleanExit) {
  testing::TempDir dir;
  const std::string run_dir = dir / "runs-r1";
  heartbeat_t logger_beat;
  bool have_beat = false;
  bus_->Subscribe<heartbeat_t>(kHeartbeatChannel, [&](const std::string&, const heartbeat_t& b) {
    if (b.service != "bdrl-logger") return;
    logger_beat = b;
    have_beat = true;
  });
  bdrl::testing::ChildProcess logger({kLogger, "--run-id", "r1", "--run-dir", run_dir});
  ASSERT_TRUE(WaitFor([&] { return have_beat; }, 20.0)) << "no heartbeat from bdrl-logger";

  for (int i = 0; i < 30; ++i) {
    bus_->Publish(kEpisodeChannel, testing::Episode("r1", i));
    bus_->Publish(kEpisodeChannel, testing::Episode("r2", i));  // another run: filtered
  }
  bus_->Publish(kAgentTrainChannel, testing::Training("r1", "agent", 30));
  bus_->Publish(kEvalChannel, testing::Evaluation("r1", 30));
  const std::vector<uint8_t> garbage(64, 0x11);
  bus_->PublishRaw(kEvalChannel, garbage.data(), static_cast<int>(garbage.size()));
  ASSERT_TRUE(WaitFor(
      [&] {
        return Counter(logger_beat, "filtered") >= 30 &&
               Counter(logger_beat, "decode_error") >= 1 && Counter(logger_beat, "events") >= 33;
      },
      10.0))
      << "logger counters: events " << Counter(logger_beat, "events") << ", filtered "
      << Counter(logger_beat, "filtered");
  EXPECT_GT(Counter(logger_beat, "bytes"), 0);
  EXPECT_EQ(Counter(logger_beat, "dropped"), 0);
  EXPECT_EQ(Counter(logger_beat, "rotations"), 0);

  const int status = logger.Stop(SIGINT);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);

  const auto events = ReadLogWithLcm(run_dir + "/log.lcmlog.00");
  int64_t episodes = 0, next_episode = 0, previous_number = -1;
  for (const auto& e : events) {
    EXPECT_NE(e.channel, kSelfTestChannel);
    EXPECT_EQ(e.event_number, previous_number + 1);
    previous_number = e.event_number;
    if (e.channel != kEpisodeChannel) continue;
    episode_summary_t episode;
    ASSERT_GE(episode.decode(e.data.data(), 0, static_cast<int>(e.data.size())), 0);
    EXPECT_EQ(episode.run_id, "r1");
    EXPECT_EQ(episode.episode, next_episode++);
    ++episodes;
  }
  EXPECT_EQ(episodes, 30);
  EXPECT_EQ(ReadEventLog(run_dir + "/log.lcmlog.00").size(), events.size());
  EXPECT_EQ(CountLines(run_dir + "/episodes.csv"), 31u);
  EXPECT_EQ(CountLines(run_dir + "/uncertainty.csv"), 31u);
  EXPECT_EQ(CountLines(run_dir + "/training.csv"), 2u);
  EXPECT_EQ(CountLines(run_dir + "/evaluation.csv"), 2u);
}

TEST_F(LoggerNetnsTest, LogplayerReplayFeedsTheDashboardModel) {
  testing::TempDir dir;
  const std::string path = RotatedLogPath(dir / "replay.lcmlog", 0);
  int64_t published = 0;
  {
    EventLogWriter log(dir / "replay.lcmlog");
    int64_t t = 1700000000000000;
    auto put = [&](const std::string& channel, const std::vector<uint8_t>& bytes) {
      log.Write(t += 1000, channel, bytes.data(), bytes.size());
      ++published;
    };
    for (int i = 0; i < 60; ++i) {
      if (i % 10 == 0) put("HEARTBEAT", testing::Encode(testing::Beat("bdrl-sim", "a", "", i)));
      put(kEpisodeChannel, testing::Encode(testing::Episode("replayed", i)));
    }
    put(kBayesTrainChannel, testing::Encode(testing::Training("replayed", "uncertainty", 60)));
    put(kVideoChannel, testing::Encode(testing::Video("replayed", 59, "/v/ep59.mp4")));
  }
  DashboardModel direct, replayed;
  for (const auto& e : ReadEventLog(path)) direct.Feed(e.channel, e.data.data(), e.data.size(), 0);
  bus_->SubscribeRaw(
      ".*",
      [&](const std::string& channel, const void* data, int size) {
        if (channel != kSelfTestChannel) {
          replayed.Feed(channel, data, static_cast<size_t>(size), MonotonicSeconds());
        }
      },
      1000);
  bdrl::testing::ChildProcess player({kLogplayer, "-s", "4", path});
  ASSERT_TRUE(WaitFor([&] { return replayed.messages() >= published; }, 20.0))
      << "received " << replayed.messages() << " of " << published;
  const RunState& a = *direct.current_run();
  const RunState& b = *replayed.current_run();
  EXPECT_EQ(b.run_id, "replayed");
  EXPECT_EQ(b.episodes, 60);
  EXPECT_EQ(b.returns, a.returns);
  EXPECT_EQ(*replayed.SuccessRate(b), *direct.SuccessRate(a));
  EXPECT_EQ(b.last_video->path, "/v/ep59.mp4");
  EXPECT_DOUBLE_EQ(b.bayes_train->bayes_action_loss, 0.75);
  EXPECT_EQ(replayed.Services(MonotonicSeconds()).size(), 1u);
  EXPECT_EQ(replayed.decode_errors(), 0);
}

}  // namespace
}  // namespace bdrl::logger
