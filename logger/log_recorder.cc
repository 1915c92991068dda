#include "logger/log_recorder.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <utility>

#include "bdrl/episode_summary_t.hpp"
#include "bdrl/evaluation_result_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "lcmtypes/lcm_validate.h"
#include "logger/run_filter.h"

namespace bdrl::logger {
namespace {

// A record stamped more than a day after its arrival has no believable timeline: an agent's
// timeline is its start time. Clocks of two hosts may differ, but not by that much.
constexpr int64_t kMaxTimelineLeadUs = int64_t{86400} * 1000000;

void MakeDirectory(const std::string& path) {
  if (mkdir(path.c_str(), 0755) != 0 && errno != EEXIST) {
    throw std::runtime_error("cannot create run folder '" + path + "': " + std::strerror(errno));
  }
}

// Decodes `msg` from the bytes; false when they are not exactly one valid Msg.
template <typename Msg>
bool Decode(const void* data, size_t size, Msg* msg) {
  return DecodeLcm(data, size, msg).ok();
}

// The record id of one row of `table`; unnumbered (timeline 0) when the row has none.
RecordId RowId(const CsvTable& table, const CsvRow& row) {
  const std::vector<RecordEntry> entries = RecordsOfRows(table.columns(), {row}, false);
  return entries.empty() ? RecordId{} : entries.front().id;
}

}  // namespace

LogRecorder::LogRecorder(LogRecorderOptions options) : options_(std::move(options)) {
  if (options_.run_dir.empty()) throw std::runtime_error("LogRecorder: empty run folder");
  MakeDirectory(options_.run_dir);
  log_ = std::make_unique<EventLogWriter>(log_base(), options_.log);
  metrics_ = std::make_unique<MetricsCsv>(options_.run_dir);
  events_ = counters_.Register("events");
  bytes_ = counters_.Register("bytes");
  dropped_ = counters_.Register("dropped");
  filtered_ = counters_.Register("filtered");
  rotations_ = counters_.Register("rotations");
  decode_error_ = counters_.Register("decode_error");
  records_ = counters_.Register("records");
  duplicates_ = counters_.Register("duplicates");
  abandoned_ = counters_.Register("abandoned");
  bad_record_ = counters_.Register("bad_record");
  LoadHeld();
}

// What the run folder already holds, so that a restarted logger writes each record once.
void LogRecorder::LoadHeld() {
  const MetricsCsv& metrics = *metrics_;
  for (const CsvTable* table :
       {&metrics.episodes(), &metrics.evaluation(), &metrics.uncertainty(), &metrics.training()}) {
    if (!table->legacy_path().empty()) {
      notes_.push_back(table->path() + " had another layout: moved to " + table->legacy_path());
    }
    if (table->truncated_line()) {
      notes_.push_back(table->path() + ": removed a last line cut off by a killed writer");
    }
  }
  const auto learn = [this](const std::vector<RecordEntry>& entries, std::set<Key>* held) {
    for (const RecordEntry& e : entries) {
      if (timelines_.Learn(e.id)) held->insert(e.id.key());
    }
  };
  learn(RecordsOfRows(metrics_->episodes().columns(), metrics_->episodes().ReadRows(), false),
        &in_csv_);
  learn(RecordsOfRows(metrics_->evaluation().columns(), metrics_->evaluation().ReadRows(), true),
        &in_csv_);
  learn(ReadCsvRecords(options_.run_dir + "/abandoned_episodes.csv", false), &in_abandoned_);
  learn(ReadCsvRecords(options_.run_dir + "/abandoned_evaluation.csv", true), &in_abandoned_);
  learn(ReadLogRecords(log_base(), options_.run_id), &in_log_);
  if (!in_csv_.empty() || !in_log_.empty()) {
    notes_.push_back("found " + std::to_string(in_csv_.size()) + " records in the CSVs and " +
                     std::to_string(in_log_.size()) + " in the event log; newest timeline " +
                     std::to_string(timelines_.latest()) + " from record " +
                     std::to_string(timelines_.latest_start()));
  }
  AbandonSuperseded();  // rows a crash left behind a rewrite
  ack_next_ = timelines_.latest_start();
  AdvanceAck();
}

void LogRecorder::OnMessage(const std::string& channel, const void* data, size_t size,
                            int64_t receive_utime, double now_s) {
  if (channel == kSelfTestChannel) return;
  switch (MatchRun(options_.run_id, channel, data, size)) {
    case RunMatch::kThisRun:
      break;
    case RunMatch::kOtherRun:
      counters_.Add(filtered_);
      return;
    case RunMatch::kUnreadable:  // a corrupt or hostile bdrl message: not even logged
      counters_.Add(decode_error_);
      return;
  }
  if (channel == kPolicySnapshotChannel) return;  // validated above; too large to keep
  if (channel == kEpisodeChannel) {
    episode_summary_t e;
    if (Decode(data, size, &e) && IdOf(e).numbered()) {
      OnRecord(
          channel, data, size, receive_utime, IdOf(e), false,
          [&] {
            metrics_->Add(e);
            ++episodes_;
          },
          EpisodeRow(e));
      FlushAll(now_s);  // every record is on disk before it is acknowledged
      SyncCounters();
      return;
    }
  } else if (channel == kEvalChannel) {
    evaluation_result_t r;
    if (Decode(data, size, &r) && IdOf(r).numbered()) {
      OnRecord(
          channel, data, size, receive_utime, IdOf(r), true, [&] { metrics_->Add(r); },
          EvaluationRow(r));
      FlushAll(now_s);
      SyncCounters();
      return;
    }
  }
  if (!log_->Write(receive_utime, channel, data, size)) counters_.Add(dropped_);
  DecodeMetrics(channel, data, size, now_s);
  SyncCounters();
}

void LogRecorder::OnRecord(const std::string& channel, const void* data, size_t size,
                           int64_t receive_utime, const RecordId& id, bool evaluation_result,
                           const std::function<void()>& write_row, const CsvRow& abandoned_row) {
  if (id.timeline > receive_utime + kMaxTimelineLeadUs) {
    counters_.Add(bad_record_);
    return;
  }
  const int64_t latest = timelines_.latest();
  if (!timelines_.Learn(id)) {
    counters_.Add(bad_record_);
    return;
  }
  if (timelines_.latest() != latest) {
    // A newer timeline (a resumed run's first record): what it redoes leaves the CSVs.
    AbandonSuperseded();
    ack_next_ = timelines_.latest_start();
    ack_changed_ = true;
  }
  bool added = false;
  if (in_log_.count(id.key()) == 0) {
    if (log_->Write(receive_utime, channel, data, size)) {
      in_log_.insert(id.key());
      added = true;
    } else {
      counters_.Add(dropped_);
    }
  }
  if (timelines_.Live(id)) {
    if (in_csv_.count(id.key()) == 0) {
      write_row();
      in_csv_.insert(id.key());
      counters_.Add(records_);
      added = true;
    }
  } else if (in_abandoned_.count(id.key()) == 0) {
    // A record of a timeline a resume has superseded, arriving late.
    WriteAbandoned(evaluation_result, abandoned_row, id);
    added = true;
  }
  if (!added) counters_.Add(duplicates_);
  if (id.timeline == timelines_.latest()) AdvanceAck();
  ack_changed_ = true;
}

void LogRecorder::AbandonSuperseded() {
  const auto rewrite = [this](CsvTable& table, bool evaluation_result, bool keep_removed) {
    std::vector<CsvRow> removed = table.Rewrite([&](const CsvRow& row) {
      const RecordId id = RowId(table, row);
      return !id.numbered() || timelines_.Live(id);
    });
    for (const CsvRow& row : removed) {
      const RecordId id = RowId(table, row);
      in_csv_.erase(id.key());
      if (keep_removed) WriteAbandoned(evaluation_result, row, id);
    }
    return removed;
  };
  // Each row goes to its abandoned file before the file it leaves is replaced.
  CsvTable& episodes = metrics_->episodes();
  const std::vector<CsvRow> redone = rewrite(episodes, false, true);
  rewrite(metrics_->evaluation(), true, true);
  rewrite(metrics_->uncertainty(), false, false);  // a view of episodes.csv's rows
  // The first training episode the resume redoes, from the episode rows it moved.
  const int episode_col = episodes.ColumnIndex("episode");
  const int evaluation_col = episodes.ColumnIndex("evaluation");
  int64_t first_redone = -1;
  for (const CsvRow& row : redone) {
    if (row.at(evaluation_col) != "0") continue;
    const int64_t e = std::stoll(row.at(episode_col));
    if (first_redone < 0 || e < first_redone) first_redone = e;
  }
  if (first_redone >= 0) AbandonAgentTraining(first_redone);
}

void LogRecorder::AbandonAgentTraining(int64_t episodes_seen) {
  // The agent's statistics after more episodes than the resumed checkpoint holds came from the
  // timeline the resume replaced. (bdrl-uncertainty's rows stay: the service is not rolled back,
  // so its history is still the one those rows describe.)
  CsvTable& training = metrics_->training();
  const int channel_col = training.ColumnIndex("channel");
  const int episode_col = training.ColumnIndex("episode");
  const std::vector<CsvRow> removed = training.Rewrite([&](const CsvRow& row) {
    return row.at(channel_col) != kAgentTrainChannel ||
           std::stoll(row.at(episode_col)) <= episodes_seen;
  });
  if (removed.empty()) return;
  if (!abandoned_training_) {
    abandoned_training_ =
        std::make_unique<CsvTable>(options_.run_dir + "/abandoned_training.csv", TrainingColumns());
  }
  for (const CsvRow& row : removed) abandoned_training_->AddRow(row);
  abandoned_training_->Flush();
}

void LogRecorder::WriteAbandoned(bool evaluation_result, const CsvRow& row, const RecordId& id) {
  if (in_abandoned_.count(id.key()) != 0) return;
  std::unique_ptr<CsvTable>& table =
      evaluation_result ? abandoned_evaluation_ : abandoned_episodes_;
  if (!table) {
    table = std::make_unique<CsvTable>(
        options_.run_dir +
            (evaluation_result ? "/abandoned_evaluation.csv" : "/abandoned_episodes.csv"),
        evaluation_result ? EvaluationColumns() : EpisodeColumns());
  }
  table->AddRow(row);
  table->Flush();
  in_abandoned_.insert(id.key());
  counters_.Add(abandoned_);
}

void LogRecorder::AdvanceAck() {
  const int64_t timeline = timelines_.latest();
  while (in_csv_.count({timeline, ack_next_}) != 0 && in_log_.count({timeline, ack_next_}) != 0) {
    ++ack_next_;
  }
}

std::optional<record_ack_t> LogRecorder::TakeAck(int64_t utime, double now_s) {
  if (!ack_changed_ && now_s - last_ack_s_ < kAckPeriodS) return std::nullopt;
  ack_changed_ = false;
  last_ack_s_ = now_s;
  record_ack_t ack{};
  ack.utime = utime;
  ack.run_id = options_.run_id;
  ack.timeline = timelines_.latest();
  ack.next_record = ack_next_;
  ack.records = static_cast<int64_t>(in_csv_.size());
  return ack;
}

void LogRecorder::DecodeMetrics(const std::string& channel, const void* data, size_t size,
                                double now_s) {
  bool ok = true;
  if (channel == kEpisodeChannel) {
    episode_summary_t episode;
    ok = Decode(data, size, &episode);
    if (ok) {
      metrics_->Add(episode);
      ++episodes_;
      FlushAll(now_s);  // every episode end is on disk
    }
  } else if (channel == kAgentTrainChannel || channel == kBayesTrainChannel) {
    training_stats_t stats;
    ok = Decode(data, size, &stats);
    if (ok) metrics_->Add(channel, stats);
  } else if (channel == kEvalChannel) {
    evaluation_result_t evaluation;
    ok = Decode(data, size, &evaluation);
    if (ok) metrics_->Add(evaluation);
  }
  if (!ok) counters_.Add(decode_error_);
}

void LogRecorder::SyncCounters() {
  counters_.Add(events_, log_->events() - counters_.Get(events_));
  counters_.Add(bytes_, log_->bytes() - counters_.Get(bytes_));
  counters_.Add(rotations_, log_->rotations() - counters_.Get(rotations_));
}

void LogRecorder::FlushAll(double now_s) {
  log_->Flush(now_s);
  metrics_->Flush();
}

void LogRecorder::Tick(double now_s) {
  if (log_->MaybeFlush(now_s)) metrics_->Flush();
}

void LogRecorder::Close(double now_s) { FlushAll(now_s); }

}  // namespace bdrl::logger
