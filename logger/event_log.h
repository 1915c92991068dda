// LCM event-log writer and reader (lcm-logger's file format), with no LCM library in them.
//
// Event layout, big-endian, 28-byte header then the two byte strings:
//   uint32 sync 0xEDA1DA01 | int64 event number | int64 timestamp (us since the Unix epoch)
//   | uint32 channel length | uint32 data length | channel (no NUL) | data (fingerprint first)
//
// Rotation: the writer fills `<base>.00`, then `<base>.01`, ... Each file is a complete log on
// its own (event numbers restart at 0, as lcm-logger's do), so lcm-logplayer replays any one.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace bdrl::logger {

inline constexpr uint32_t kEventLogSync = 0xEDA1DA01;
inline constexpr int kEventHeaderBytes = 28;

struct LogEvent {
  int64_t event_number = 0;
  int64_t timestamp_us = 0;
  std::string channel;
  std::vector<uint8_t> data;
};

struct EventLogWriterOptions {
  int64_t max_file_bytes = 256LL << 20;  // rotate before a file would exceed this
  int max_files = 0;                     // keep at most this many files (oldest deleted); 0: all
  double flush_period_s = 1.0;           // MaybeFlush writes out at least this often
};

// `<base>.NN` with NN two digits (three and more once past 99).
std::string RotatedLogPath(const std::string& base, int index);
// The existing files `<base>.00`, `<base>.01`, ... in order (stops at the first gap).
std::vector<std::string> ListRotatedLogs(const std::string& base);

class EventLogWriter {
 public:
  // Opens the first free `<base>.NN` (never overwrites an earlier log). Throws
  // std::runtime_error when the file cannot be created.
  explicit EventLogWriter(std::string base, EventLogWriterOptions options = {});
  ~EventLogWriter();
  EventLogWriter(const EventLogWriter&) = delete;
  EventLogWriter& operator=(const EventLogWriter&) = delete;

  // Appends one event (rotating first if the cap would be passed). Returns false, and
  // counts a write error, when the bytes could not be written.
  bool Write(int64_t timestamp_us, const std::string& channel, const void* data, size_t size);
  // Writes buffered bytes to the file now.
  void Flush(double now_s);
  // Flushes when flush_period_s has passed since the last flush. Returns true if it did.
  bool MaybeFlush(double now_s);

  const std::string& current_path() const { return path_; }
  int64_t events() const { return events_; }
  int64_t bytes() const { return total_bytes_; }
  int64_t rotations() const { return rotations_; }
  int64_t write_errors() const { return write_errors_; }

 private:
  void Open(int index);
  void Rotate();

  std::string base_;
  EventLogWriterOptions options_;
  std::FILE* file_ = nullptr;
  std::string path_;
  int index_ = 0;
  int first_index_ = 0;
  int64_t file_bytes_ = 0;
  int64_t file_events_ = 0;
  int64_t events_ = 0, total_bytes_ = 0, rotations_ = 0, write_errors_ = 0;
  double last_flush_s_ = -1e300;
  std::vector<uint8_t> header_;
};

// Reads events in order. A log cut off by a killed writer ends at the last whole event; bytes
// that do not start with the sync word are skipped up to the next one (counted).
class EventLogReader {
 public:
  // Throws std::runtime_error when the file cannot be opened.
  explicit EventLogReader(const std::string& path);
  ~EventLogReader();
  EventLogReader(const EventLogReader&) = delete;
  EventLogReader& operator=(const EventLogReader&) = delete;

  // The next whole event, or nullopt at the end of the file or of the whole events. When
  // the file grows later (a live log), a later call goes on from the same place.
  std::optional<LogEvent> Next();
  // The next whole event on a channel `want` accepts; the data of the others is skipped
  // unread, so scanning a large log for a few channels stays cheap.
  std::optional<LogEvent> NextOn(const std::function<bool(const std::string&)>& want);

  bool truncated() const { return truncated_; }  // the last Next() met a partial event
  int64_t skipped_bytes() const { return skipped_bytes_; }

 private:
  bool ReadExact(void* out, size_t size);

  std::FILE* file_ = nullptr;
  long offset_ = 0;  // start of the next unread event
  bool truncated_ = false;
  int64_t skipped_bytes_ = 0;
};

// All whole events of one file.
std::vector<LogEvent> ReadEventLog(const std::string& path);

}  // namespace bdrl::logger
