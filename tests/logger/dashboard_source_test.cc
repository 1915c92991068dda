#include "logger/dashboard_source.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "logger/event_log.h"
#include "logger/messages.h"
#include "logger/temp_dir.h"

namespace bdrl::logger {
namespace {

void WriteEpisode(EventLogWriter& log, int64_t index) {
  const episode_summary_t e = testing::Episode("alpha", index);
  const std::vector<uint8_t> bytes = testing::Encode(e);
  log.Write(e.utime, "AGENT_EPISODE", bytes.data(), bytes.size());
  log.Flush(0.0);
}

double SecondsOf(int64_t index) {
  return static_cast<double>(testing::Episode("alpha", index).utime) * 1e-6;
}

TEST(LogSource, ReadsTheRotatedSetInOrderOnTheLogsClock) {
  testing::TempDir dir;
  const std::string base = dir / "log.lcmlog";
  {
    EventLogWriterOptions tiny;
    tiny.max_file_bytes = kEventHeaderBytes;  // one event a file
    EventLogWriter writer(base, tiny);
    for (int i = 0; i < 3; ++i) WriteEpisode(writer, i);
  }
  ASSERT_EQ(ListRotatedLogs(base).size(), 3u);
  LogSource source(base);
  EXPECT_EQ(source.name(), "log " + base);
  EXPECT_EQ(source.fd(), -1);
  DashboardModel model;
  double now_s = 0.0;
  EXPECT_TRUE(source.Poll(&model, &now_s));
  ASSERT_NE(model.current_run(), nullptr);
  EXPECT_EQ(model.current_run()->returns, (std::vector<double>{-50.0, -49.0, -48.0}));
  EXPECT_DOUBLE_EQ(now_s, SecondsOf(2));  // the newest timestamp read
  EXPECT_FALSE(source.Poll(&model, &now_s));

  // One file of the set, named itself, is read alone.
  LogSource one(RotatedLogPath(base, 1));
  DashboardModel single;
  double later = 1e12;  // the clock never goes back
  EXPECT_TRUE(one.Poll(&single, &later));
  EXPECT_EQ(single.current_run()->returns, (std::vector<double>{-49.0}));
  EXPECT_EQ(later, 1e12);
}

TEST(LogSource, FollowsALogStillBeingWritten) {
  testing::TempDir dir;
  EventLogWriter writer(dir / "log.lcmlog");
  WriteEpisode(writer, 0);
  LogSource source(dir / "log.lcmlog");
  DashboardModel model;
  double now_s = 0.0;
  EXPECT_TRUE(source.Poll(&model, &now_s));
  EXPECT_FALSE(source.Poll(&model, &now_s));
  WriteEpisode(writer, 1);
  WriteEpisode(writer, 2);
  EXPECT_TRUE(source.Poll(&model, &now_s));
  EXPECT_EQ(model.current_run()->returns, (std::vector<double>{-50.0, -49.0, -48.0}));
  EXPECT_DOUBLE_EQ(now_s, SecondsOf(2));
}

TEST(LogSource, NamesAMissingLog) {
  testing::TempDir dir;
  try {
    LogSource source(dir / "none.lcmlog");
    ADD_FAILURE() << "opened a missing log";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("none.lcmlog"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace bdrl::logger
