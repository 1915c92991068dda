// The agent's records (episode summaries on AGENT_EPISODE, evaluation results on AGENT_EVAL) as
// numbered entries of a run folder, with no LCM: which of them are live, which a resume
// abandoned, what the CSVs and the event log hold, and the final check of a run's records.
//
// Every record carries (record, timeline, timeline_start): its number in the run folder (one
// sequence for both types, from 0), the id of the agent process's timeline (a new run and each
// resume start a new, larger one) and the first record of that timeline (what its checkpoint
// had published; 0 for a new run). A resume redoes everything after its checkpoint, so record r
// belongs to the newest timeline that starts at or before r; a record of an older timeline with
// a number from there on was abandoned. Timeline 0 marks a message that is not numbered (tools,
// tests): it is recorded as it comes, never de-duplicated nor abandoned.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "bdrl/episode_summary_t.hpp"
#include "bdrl/evaluation_result_t.hpp"

namespace bdrl::logger {

inline constexpr const char* kRecordAckChannel = "RECORD_ACK";

struct RecordId {
  int64_t timeline = 0, record = 0, timeline_start = 0;
  bool numbered() const { return timeline != 0; }
  std::pair<int64_t, int64_t> key() const { return {timeline, record}; }
};

RecordId IdOf(const episode_summary_t& episode);
RecordId IdOf(const evaluation_result_t& evaluation);

// The timelines of one run folder and the owner of each record number.
class RecordTimelines {
 public:
  // Learns a numbered record's timeline. False (nothing learnt) for an id that cannot be one:
  // negative numbers, timeline_start above record, a start that contradicts the one known for
  // that timeline, or more than kMaxTimelines timelines.
  bool Learn(const RecordId& id);
  // The newest timeline (0: none) and its first record.
  int64_t latest() const { return starts_.empty() ? 0 : starts_.rbegin()->first; }
  int64_t latest_start() const { return starts_.empty() ? 0 : starts_.rbegin()->second; }
  // The timeline record number `record` belongs to: the newest one starting at or before it
  // (0: none).
  int64_t Owner(int64_t record) const;
  // A known, numbered id whose timeline owns its number.
  bool Live(const RecordId& id) const { return id.numbered() && Owner(id.record) == id.timeline; }
  size_t size() const { return starts_.size(); }

  static constexpr size_t kMaxTimelines = 10000;

 private:
  std::map<int64_t, int64_t> starts_;  // timeline -> timeline_start
};

// One record as a reader of the run folder sees it.
struct RecordEntry {
  RecordId id;
  bool evaluation_result = false;  // AGENT_EVAL (else an episode summary)
  bool evaluation = false;         // summary of an evaluation episode
  int64_t episode = 0;
};

// The numbered records in the rows of a numbered CSV (episodes.csv, evaluation.csv or their
// abandoned_*.csv); `header` names the columns. Rows without the record columns, unreadable or
// unnumbered ones are skipped.
std::vector<RecordEntry> RecordsOfRows(const std::vector<std::string>& header,
                                       const std::vector<std::vector<std::string>>& rows,
                                       bool evaluation_results);
// The same from a file; an absent file has none.
std::vector<RecordEntry> ReadCsvRecords(const std::string& path, bool evaluation_results);
// The numbered records of `run_id` ("" any) in the event logs <log_base>.00, .01, ...: the
// AGENT_EPISODE and AGENT_EVAL events that validate as their type.
std::vector<RecordEntry> ReadLogRecords(const std::string& log_base, const std::string& run_id);

// What the agent says a run folder must hold (its records.json).
struct RecordExpectation {
  int64_t records = 0;        // records 0 .. records-1
  int64_t first_episode = 0;  // training episodes first_episode .. episodes-1
  int64_t episodes = 0;
};
// The agent's runs/<run>/records.json; nullopt when it is missing or unreadable.
std::optional<RecordExpectation> ReadRecordExpectation(const std::string& path);

// The final check of a run folder's records against the agent's count.
struct RecordAudit {
  struct Sink {
    std::string name;              // "episodes.csv + evaluation.csv", "log.lcmlog"
    int64_t live = 0;              // distinct live records in [0, records)
    std::vector<int64_t> missing;  // live records absent (first kMaxListed)
    int64_t missing_count = 0;
    int64_t duplicates = 0;  // extra copies of a live record
    int64_t beyond = 0;      // live records numbered records or above
  };
  RecordExpectation expected;
  Sink csv, log;
  int64_t training_present = 0;           // distinct expected training episodes in episodes.csv
  std::vector<int64_t> missing_episodes;  // expected training episodes absent (first kMaxListed)
  int64_t missing_episode_count = 0;
  int64_t duplicate_episodes = 0;  // live training rows repeating an episode index
  int64_t abandoned = 0;           // rows in abandoned_episodes.csv / abandoned_evaluation.csv

  bool ok() const;
  // One line naming every shortfall ("" when ok).
  std::string Describe() const;

  static constexpr size_t kMaxListed = 1000;
};

// Audits `run_dir` (episodes.csv, evaluation.csv, the abandoned_*.csv files and log.lcmlog.NN).
RecordAudit AuditRunRecords(const std::string& run_dir, const std::string& run_id,
                            const RecordExpectation& expected);

// "3, 5-9, 12" for sorted numbers.
std::string DescribeRanges(const std::vector<int64_t>& sorted, int64_t total);

}  // namespace bdrl::logger
