// The logic of bdrl-logger with no LCM: every received message goes into the event log of the
// run folder; episode, training and evaluation messages also become CSV rows. The shell feeds
// OnMessage() from a raw ".*" subscription and calls Tick() from its loop.
//
// Run folder: <run_dir>/log.lcmlog.00, .01, ... (EventLogWriter rotation) and the CSVs of
// logger/csv_writer.h. Counters (heartbeat): events, bytes, dropped (not written: write
// error), filtered (another run's), rotations, decode_error (a bdrl message that fails
// validation, dropped unlogged, or a known channel that does not decode as its type), records
// (numbered records written), duplicates (a record already held, dropped: re-sent or repeated),
// abandoned (rows moved to abandoned_*.csv because a resume redid them), bad_record (a record
// number that cannot be one, dropped unlogged).
//
// Numbered records (logger/record_ledger.h) go into the CSVs and the event log exactly once
// each: the recorder learns at start what episodes.csv, evaluation.csv and the logs already hold
// (so a restarted logger continues), writes a record only where it is missing, and acknowledges
// with record_ack_t what both hold (TakeAck). When a resumed run's first record shows a newer
// timeline, the rows it supersedes leave episodes.csv, evaluation.csv and uncertainty.csv for
// abandoned_episodes.csv and abandoned_evaluation.csv, and training.csv's AGENT_TRAIN rows
// after the first redone episode for abandoned_training.csv: every reader of the CSVs then sees
// the resumed run's records only, and nothing is lost. The event log keeps every record as received
// once (it is the wire's history); a reader tells the abandoned ones by their timelines.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "bdrl/record_ack_t.hpp"
#include "common/counters.h"
#include "logger/csv_writer.h"
#include "logger/event_log.h"
#include "logger/record_ledger.h"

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
  // The acknowledgement to publish now on kRecordAckChannel, if one is due: after a record
  // changed what is held, and every ack_period_s (so an agent that missed one, or a restarted
  // logger's first, is heard).
  std::optional<record_ack_t> TakeAck(int64_t utime, double now_s);

  const CounterSet& counters() const { return counters_; }
  const EventLogWriter& log() const { return *log_; }
  const MetricsCsv& metrics() const { return *metrics_; }
  std::string log_base() const { return options_.run_dir + "/log.lcmlog"; }
  int64_t episodes() const { return episodes_; }
  const RecordTimelines& timelines() const { return timelines_; }
  // The newest timeline's records from its start below this one are all in the CSVs and the log.
  int64_t ack_next() const { return ack_next_; }
  // What the recorder found and did at start (a renamed legacy CSV, a cut-off line, records
  // found), for the service's log.
  const std::vector<std::string>& startup_notes() const { return notes_; }

  static constexpr double kAckPeriodS = 1.0;

 private:
  using Key = std::pair<int64_t, int64_t>;  // (timeline, record)
  void LoadHeld();
  void DecodeMetrics(const std::string& channel, const void* data, size_t size, double now_s);
  // A numbered record: logged and written where it is missing. `row` writes its CSV rows.
  void OnRecord(const std::string& channel, const void* data, size_t size, int64_t receive_utime,
                const RecordId& id, bool evaluation_result, const std::function<void()>& write_row,
                const CsvRow& abandoned_row);
  // Moves training.csv's AGENT_TRAIN rows after `episodes_seen` to abandoned_training.csv.
  void AbandonAgentTraining(int64_t episodes_seen);
  // Moves the CSV rows no longer live (a newer timeline started below them) to abandoned_*.csv.
  void AbandonSuperseded();
  void WriteAbandoned(bool evaluation_result, const CsvRow& row, const RecordId& id);
  void AdvanceAck();
  void FlushAll(double now_s);
  void SyncCounters();

  LogRecorderOptions options_;
  std::unique_ptr<EventLogWriter> log_;
  std::unique_ptr<MetricsCsv> metrics_;
  std::unique_ptr<CsvTable> abandoned_episodes_, abandoned_evaluation_,
      abandoned_training_;  // opened when needed
  CounterSet counters_;
  int events_, bytes_, dropped_, filtered_, rotations_, decode_error_;
  int records_, duplicates_, abandoned_, bad_record_;
  int64_t episodes_ = 0;
  RecordTimelines timelines_;
  std::set<Key> in_csv_, in_log_, in_abandoned_;
  int64_t ack_next_ = 0;
  bool ack_changed_ = true;
  double last_ack_s_ = -1e300;
  std::vector<std::string> notes_;
};

}  // namespace bdrl::logger
