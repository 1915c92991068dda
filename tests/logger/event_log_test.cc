// The event-log writer and reader: exact format (checked with LCM's own C reader), truncated
// logs, corrupt bytes, rotation at the size cap, and the flush period.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common/lcm_log.h"
#include "logger/event_log.h"
#include "tests/logger/messages.h"
#include "tests/logger/temp_dir.h"

namespace bdrl::logger {
namespace {

using testing::TempDir;
namespace fs = std::filesystem;

std::vector<uint8_t> Payload(int index) {
  std::vector<uint8_t> bytes(static_cast<size_t>(10 + 37 * index % 500));
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<uint8_t>(i * 7 + index);
  return bytes;
}

std::string ChannelOf(int index) { return index % 3 == 0 ? "HEARTBEAT" : "AGENT_EPISODE"; }

// Writes `count` events to `<base>.00` and returns the file's path.
std::string WriteEvents(const std::string& base, int count, EventLogWriterOptions options = {}) {
  EventLogWriter writer(base, options);
  for (int i = 0; i < count; ++i) {
    const auto data = Payload(i);
    EXPECT_TRUE(writer.Write(1700000000000000 + i, ChannelOf(i), data.data(), data.size()));
  }
  return RotatedLogPath(base, 0);
}

TEST(EventLogTest, HeaderBytesAreTheLcmFormat) {
  TempDir dir;
  EventLogWriter writer(dir / "log");
  const std::string data = "abc";
  writer.Write(0x0102030405060708, "CH", data.data(), data.size());
  writer.Flush(0);
  std::ifstream in(writer.current_path(), std::ios::binary);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), {});
  const std::vector<uint8_t> expected = {0xED, 0xA1, 0xDA, 0x01, 0, 0, 0,   0,   0,   0,   0,
                                         0,    1,    2,    3,    4, 5, 6,   7,   8,   0,   0,
                                         0,    2,    0,    0,    0, 3, 'C', 'H', 'a', 'b', 'c'};
  EXPECT_EQ(bytes, expected);
  EXPECT_EQ(writer.bytes(), 33);
}

TEST(EventLogTest, RoundTripWithOwnReaderAndWithLcmReader) {
  TempDir dir;
  const std::string path = WriteEvents(dir / "log.lcmlog", 200);
  const auto ours = ReadEventLog(path);
  const auto lcm = ReadLogWithLcm(path);
  ASSERT_EQ(ours.size(), 200u);
  ASSERT_EQ(lcm.size(), 200u);
  for (int i = 0; i < 200; ++i) {
    const auto k = static_cast<size_t>(i);
    EXPECT_EQ(ours[k].event_number, i);
    EXPECT_EQ(ours[k].timestamp_us, 1700000000000000 + i);
    EXPECT_EQ(ours[k].channel, ChannelOf(i));
    EXPECT_EQ(ours[k].data, Payload(i));
    EXPECT_EQ(lcm[k].event_number, i);
    EXPECT_EQ(lcm[k].timestamp_us, ours[k].timestamp_us);
    EXPECT_EQ(lcm[k].channel, ours[k].channel);
    EXPECT_EQ(lcm[k].data, ours[k].data);
  }
}

TEST(EventLogTest, TruncatedLogReadsUpToTheLastWholeEvent) {
  TempDir dir;
  const std::string path = WriteEvents(dir / "log", 5);
  const auto whole = ReadEventLog(path);
  std::vector<uintmax_t> ends;  // file offset after each event
  uintmax_t offset = 0;
  for (const auto& e : whole) {
    offset += static_cast<uintmax_t>(kEventHeaderBytes) + e.channel.size() + e.data.size();
    ends.push_back(offset);
  }
  ASSERT_EQ(fs::file_size(path), ends.back());
  // Every cut inside the last two events (a writer killed mid-write).
  for (uintmax_t cut = ends[2]; cut < ends[4]; ++cut) {
    const std::string copy = dir / "cut";
    fs::copy_file(path, copy, fs::copy_options::overwrite_existing);
    fs::resize_file(copy, cut);
    EventLogReader reader(copy);
    size_t count = 0;
    while (reader.Next()) ++count;
    const size_t expected = cut >= ends[3] ? 4 : 3;
    ASSERT_EQ(count, expected) << "cut at " << cut;
    EXPECT_EQ(reader.truncated(), cut != ends[2] && cut != ends[3]) << "cut at " << cut;
  }
}

TEST(EventLogTest, GrowingLogIsFollowed) {
  TempDir dir;
  EventLogWriter writer(dir / "live");
  EventLogReader reader(writer.current_path());
  const auto data = Payload(1);
  writer.Write(1, "A", data.data(), data.size());
  writer.Flush(0);
  ASSERT_TRUE(reader.Next());
  EXPECT_FALSE(reader.Next());
  writer.Write(2, "B", data.data(), data.size());
  writer.Flush(1);
  const auto next = reader.Next();
  ASSERT_TRUE(next);
  EXPECT_EQ(next->channel, "B");
}

TEST(EventLogTest, CorruptBytesAreSkippedToTheNextEvent) {
  TempDir dir;
  const std::string path = WriteEvents(dir / "log", 3);
  const auto whole = ReadEventLog(path);
  // Overwrite the sync word of event 1: events 0 and 2 remain.
  std::fstream file(path, std::ios::in | std::ios::out | std::ios::binary);
  file.seekp(static_cast<std::streamoff>(kEventHeaderBytes + whole[0].channel.size() +
                                         whole[0].data.size()));
  file.write("XXXX", 4);
  file.close();
  EventLogReader reader(path);
  std::vector<int64_t> numbers;
  while (auto event = reader.Next()) numbers.push_back(event->event_number);
  EXPECT_EQ(numbers, (std::vector<int64_t>{0, 2}));
  EXPECT_GT(reader.skipped_bytes(), 0);
}

TEST(EventLogTest, RotatesAtTheSizeCapAndEachFileIsAWholeLog) {
  TempDir dir;
  EventLogWriterOptions options;
  options.max_file_bytes = 4096;
  const std::string base = dir / "log.lcmlog";
  int64_t rotations = 0;
  {
    EventLogWriter writer(base, options);
    for (int i = 0; i < 100; ++i) {
      const auto data = Payload(i);
      writer.Write(i, ChannelOf(i), data.data(), data.size());
    }
    rotations = writer.rotations();
  }
  const auto files = ListRotatedLogs(base);
  ASSERT_GT(files.size(), 3u);
  EXPECT_EQ(static_cast<int64_t>(files.size()), rotations + 1);
  EXPECT_EQ(files[0], base + ".00");
  EXPECT_EQ(files[1], base + ".01");
  int64_t next_timestamp = 0;
  for (const auto& file : files) {
    EXPECT_LE(fs::file_size(file), 4096u) << file;
    const auto events = ReadLogWithLcm(file);
    ASSERT_FALSE(events.empty());
    EXPECT_EQ(events.front().event_number, 0) << file;
    for (const auto& e : events) EXPECT_EQ(e.timestamp_us, next_timestamp++);
  }
  EXPECT_EQ(next_timestamp, 100);
}

TEST(EventLogTest, MaxFilesDeletesTheOldestAndRestartNeverOverwrites) {
  TempDir dir;
  EventLogWriterOptions options;
  options.max_file_bytes = 1024;
  options.max_files = 2;
  const std::string base = dir / "log";
  {
    EventLogWriter writer(base, options);
    for (int i = 0; i < 50; ++i) {
      const auto data = Payload(i);
      writer.Write(i, "A", data.data(), data.size());
    }
  }
  const auto kept = ListRotatedLogs(base);
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_FALSE(fs::exists(base + ".00"));
  EventLogWriter again(base, options);
  const int newest = std::stoi(kept.back().substr(base.size() + 1));
  EXPECT_EQ(again.current_path(), RotatedLogPath(base, newest + 1));
}

TEST(EventLogTest, MaybeFlushWritesOutOncePerPeriod) {
  TempDir dir;
  EventLogWriter writer(dir / "log");
  const auto data = Payload(3);
  writer.Write(1, "A", data.data(), data.size());
  EXPECT_TRUE(writer.MaybeFlush(10.0));
  EXPECT_EQ(static_cast<int64_t>(fs::file_size(writer.current_path())), writer.bytes());
  writer.Write(2, "A", data.data(), data.size());
  EXPECT_FALSE(writer.MaybeFlush(10.5));
  EXPECT_LT(static_cast<int64_t>(fs::file_size(writer.current_path())), writer.bytes());
  EXPECT_TRUE(writer.MaybeFlush(11.0));
  EXPECT_EQ(static_cast<int64_t>(fs::file_size(writer.current_path())), writer.bytes());
}

}  // namespace
}  // namespace bdrl::logger
