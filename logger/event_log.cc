#include "logger/event_log.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <utility>

namespace bdrl::logger {
namespace {

constexpr uint32_t kMaxChannelBytes = 1024;     // LCM allows 63; anything longer is corrupt
constexpr uint32_t kMaxDataBytes = 1u << 28;    // LCM_MAX_MESSAGE_SIZE
constexpr size_t kWriteBufferBytes = 1u << 20;  // stdio buffer of the writer
constexpr int kMaxLogIndex = 10000;             // highest .NN looked for

void PutBigEndian(uint8_t* out, uint64_t value, int bytes) {
  for (int i = bytes - 1; i >= 0; --i) {
    out[i] = static_cast<uint8_t>(value & 0xFF);
    value >>= 8;
  }
}

uint64_t GetBigEndian(const uint8_t* in, int bytes) {
  uint64_t value = 0;
  for (int i = 0; i < bytes; ++i) value = (value << 8) | in[i];
  return value;
}

bool FileExists(const std::string& path) {
  struct stat info {};
  return stat(path.c_str(), &info) == 0;
}

}  // namespace

std::string RotatedLogPath(const std::string& base, int index) {
  char suffix[16];
  std::snprintf(suffix, sizeof(suffix), ".%02d", index);
  return base + suffix;
}

std::vector<std::string> ListRotatedLogs(const std::string& base) {
  std::vector<std::string> paths;
  int index = 0;
  // Skip files deleted by max_files: start at the first one that exists.
  while (index < kMaxLogIndex && !FileExists(RotatedLogPath(base, index))) ++index;
  for (; FileExists(RotatedLogPath(base, index)); ++index) {
    paths.push_back(RotatedLogPath(base, index));
  }
  return paths;
}

// ---- EventLogWriter ----

EventLogWriter::EventLogWriter(std::string base, EventLogWriterOptions options)
    : base_(std::move(base)), options_(options), header_(kEventHeaderBytes) {
  if (options_.max_file_bytes < kEventHeaderBytes) {
    throw std::runtime_error("EventLogWriter: max_file_bytes must be at least 28");
  }
  // Continue after the newest existing file of the set (never overwrite an earlier log).
  int index = 0;
  while (index < kMaxLogIndex && !FileExists(RotatedLogPath(base_, index))) ++index;
  if (index == kMaxLogIndex) index = 0;
  while (FileExists(RotatedLogPath(base_, index))) ++index;
  first_index_ = index;
  Open(index);
}

EventLogWriter::~EventLogWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void EventLogWriter::Open(int index) {
  index_ = index;
  path_ = RotatedLogPath(base_, index);
  file_ = std::fopen(path_.c_str(), "wb");
  if (file_ == nullptr) {
    throw std::runtime_error("EventLogWriter: cannot create '" + path_ +
                             "': " + std::strerror(errno));
  }
  std::setvbuf(file_, nullptr, _IOFBF, kWriteBufferBytes);
  file_bytes_ = 0;
  file_events_ = 0;
}

void EventLogWriter::Rotate() {
  std::fclose(file_);
  file_ = nullptr;
  Open(index_ + 1);
  ++rotations_;
  if (options_.max_files > 0) {
    const int oldest_kept = index_ - options_.max_files + 1;
    for (int i = first_index_; i < oldest_kept; ++i) std::remove(RotatedLogPath(base_, i).c_str());
    if (oldest_kept > first_index_) first_index_ = oldest_kept;
  }
}

bool EventLogWriter::Write(int64_t timestamp_us, const std::string& channel, const void* data,
                           size_t size) {
  const int64_t event_bytes =
      kEventHeaderBytes + static_cast<int64_t>(channel.size()) + static_cast<int64_t>(size);
  if (file_events_ > 0 && file_bytes_ + event_bytes > options_.max_file_bytes) Rotate();
  uint8_t* h = header_.data();
  PutBigEndian(h, kEventLogSync, 4);
  PutBigEndian(h + 4, static_cast<uint64_t>(file_events_), 8);
  PutBigEndian(h + 12, static_cast<uint64_t>(timestamp_us), 8);
  PutBigEndian(h + 20, channel.size(), 4);
  PutBigEndian(h + 24, size, 4);
  const bool ok = std::fwrite(h, 1, header_.size(), file_) == header_.size() &&
                  std::fwrite(channel.data(), 1, channel.size(), file_) == channel.size() &&
                  (size == 0 || std::fwrite(data, 1, size, file_) == size);
  if (!ok) {
    ++write_errors_;
    return false;
  }
  file_bytes_ += event_bytes;
  ++file_events_;
  ++events_;
  total_bytes_ += event_bytes;
  return true;
}

void EventLogWriter::Flush(double now_s) {
  if (std::fflush(file_) != 0) ++write_errors_;
  last_flush_s_ = now_s;
}

bool EventLogWriter::MaybeFlush(double now_s) {
  if (now_s - last_flush_s_ < options_.flush_period_s) return false;
  Flush(now_s);
  return true;
}

// ---- EventLogReader ----

EventLogReader::EventLogReader(const std::string& path) {
  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr) {
    throw std::runtime_error("cannot open log '" + path + "': " + std::strerror(errno));
  }
}

EventLogReader::~EventLogReader() {
  if (file_ != nullptr) std::fclose(file_);
}

bool EventLogReader::ReadExact(void* out, size_t size) {
  return size == 0 || std::fread(out, 1, size, file_) == size;
}

std::optional<LogEvent> EventLogReader::Next() { return NextOn(nullptr); }

std::optional<LogEvent> EventLogReader::NextOn(
    const std::function<bool(const std::string&)>& want) {
  truncated_ = false;
  while (true) {
    std::clearerr(file_);
    if (std::fseek(file_, offset_, SEEK_SET) != 0) return std::nullopt;
    uint8_t h[kEventHeaderBytes];
    const size_t got = std::fread(h, 1, sizeof(h), file_);
    if (got == 0) return std::nullopt;  // clean end
    if (got >= 4 && GetBigEndian(h, 4) != kEventLogSync) {
      // Not an event start: skip one byte and look for the next sync word.
      ++offset_;
      ++skipped_bytes_;
      continue;
    }
    if (got < sizeof(h)) {
      truncated_ = true;
      return std::nullopt;
    }
    const auto channel_bytes = static_cast<uint32_t>(GetBigEndian(h + 20, 4));
    const auto data_bytes = static_cast<uint32_t>(GetBigEndian(h + 24, 4));
    if (channel_bytes > kMaxChannelBytes || data_bytes > kMaxDataBytes) {
      ++offset_;
      ++skipped_bytes_;
      continue;
    }
    LogEvent event;
    event.event_number = static_cast<int64_t>(GetBigEndian(h + 4, 8));
    event.timestamp_us = static_cast<int64_t>(GetBigEndian(h + 12, 8));
    event.channel.resize(channel_bytes);
    if (!ReadExact(event.channel.data(), channel_bytes)) {
      truncated_ = true;
      return std::nullopt;
    }
    const long next = offset_ + static_cast<long>(sizeof(h) + channel_bytes + data_bytes);
    if (want && !want(event.channel)) {
      // Skipped unread, but only when the whole event is there: a cut-off one ends the file.
      if (std::fseek(file_, 0, SEEK_END) != 0 || std::ftell(file_) < next) {
        truncated_ = true;
        return std::nullopt;
      }
      offset_ = next;
      continue;
    }
    event.data.resize(data_bytes);
    if (!ReadExact(event.data.data(), data_bytes)) {
      truncated_ = true;
      return std::nullopt;
    }
    offset_ = next;
    return event;
  }
}

std::vector<LogEvent> ReadEventLog(const std::string& path) {
  EventLogReader reader(path);
  std::vector<LogEvent> events;
  while (auto event = reader.Next()) events.push_back(std::move(*event));
  return events;
}

}  // namespace bdrl::logger
