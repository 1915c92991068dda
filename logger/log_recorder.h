// The logic of bdrl-logger with no LCM: every received message goes into the event log of the
// run folder; episode, training and evaluation messages also become CSV rows. The shell feeds
// OnMessage() from a raw ".*" subscription and calls Tick() from its loop.
//
// Run folder: <run_dir>/log.lcmlog.00, .01, ... (EventLogWriter rotation) and the CSVs of
// logger/csv_writer.h. Counters (heartbeat): events, bytes, dropped (not written: write
// error), filtered (another run's), rotations, decode_error (a bdrl message that fails
// validation, dropped unlogged, or a known channel that does not decode as its type).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "common/counters.h"
#include "logger/csv_writer.h"
#include "logger/event_log.h"

namespace bdrl::logger {

struct LogRecorderOptions {
  std::string run_dir;        // created if missing (one level)
  std::string run_id;         // keep only this run's messages; "" keeps all
  EventLogWriterOptions log;  // size cap, rotation, flush period
};

class LogRecorder {
 public:
  // Throws std::runtime_error when the run folder or its files cannot be created.
  explicit LogRecorder(LogRecorderOptions options);

  // One received message; `receive_utime` stamps the event. `now_s` is the monotonic clock.
  void OnMessage(const std::string& channel, const void* data, size_t size, int64_t receive_utime,
                 double now_s);
  // Periodic work: flush log and CSVs once a flush period has passed.
  void Tick(double now_s);
  // Writes everything out (clean exit).
  void Close(double now_s);

  const CounterSet& counters() const { return counters_; }
  const EventLogWriter& log() const { return *log_; }
  const MetricsCsv& metrics() const { return *metrics_; }
  std::string log_base() const { return options_.run_dir + "/log.lcmlog"; }
  int64_t episodes() const { return episodes_; }

 private:
  void DecodeMetrics(const std::string& channel, const void* data, size_t size, double now_s);
  void FlushAll(double now_s);
  void SyncCounters();

  LogRecorderOptions options_;
  std::unique_ptr<EventLogWriter> log_;
  std::unique_ptr<MetricsCsv> metrics_;
  CounterSet counters_;
  int events_, bytes_, dropped_, filtered_, rotations_, decode_error_;
  int64_t episodes_ = 0;
};

}  // namespace bdrl::logger
