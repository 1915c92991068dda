// Numbered records in bdrl-logger: the timeline rule, each record once in the CSVs and the log
// (re-sent copies dropped and counted), the acknowledgement, a restarted recorder that knows
// what the folder holds, a resume that moves the rows it redoes to abandoned_*.csv, cut-off and
// legacy CSVs, bad record numbers, and the final audit of a run folder.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "logger/csv_writer.h"
#include "logger/event_log.h"
#include "logger/log_recorder.h"
#include "logger/record_ledger.h"
#include "logger/run_filter.h"
#include "tests/logger/messages.h"
#include "tests/logger/temp_dir.h"

namespace bdrl::logger {
namespace {

using testing::Encode;
using testing::TempDir;

constexpr int64_t kT0 = 1700000000000000;  // a timeline id: an agent's start, microseconds
constexpr int64_t kT1 = kT0 + 3600000000;  // the resumed agent, an hour later
constexpr int64_t kNow = kT1 + 7200000000;

std::vector<std::string> ReadLines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// Training episode `episode` as record `record` of `timeline`.
episode_summary_t Numbered(int64_t episode, int64_t record, int64_t timeline, int64_t start) {
  episode_summary_t e = testing::Episode("run", episode);
  e.record = record;
  e.timeline = timeline;
  e.timeline_start = start;
  return e;
}

evaluation_result_t NumberedEval(int64_t episode, int64_t record, int64_t timeline, int64_t start) {
  evaluation_result_t r = testing::Evaluation("run", episode);
  r.record = record;
  r.timeline = timeline;
  r.timeline_start = start;
  return r;
}

template <typename Msg>
void Send(LogRecorder& recorder, const std::string& channel, const Msg& msg) {
  const auto bytes = Encode(msg);
  recorder.OnMessage(channel, bytes.data(), bytes.size(), kNow, 0.0);
}

LogRecorderOptions Options(const TempDir& dir) {
  LogRecorderOptions o;
  o.run_dir = dir / "run";
  o.run_id = "run";
  return o;
}

// Column `name` of every row of a CSV file.
std::vector<std::string> Column(const std::string& path, const std::string& name) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  std::vector<CsvRow> rows = ParseCsv(text.str());
  std::vector<std::string> values;
  if (rows.empty()) return values;
  const auto& header = rows.front();
  const size_t at =
      static_cast<size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  for (size_t i = 1; i < rows.size(); ++i) values.push_back(rows[i].at(at));
  return values;
}

size_t LogEvents(const std::string& run_dir, const std::string& channel) {
  size_t n = 0;
  for (const auto& path : ListRotatedLogs(run_dir + "/log.lcmlog")) {
    for (const auto& e : ReadEventLog(path)) n += e.channel == channel ? 1 : 0;
  }
  return n;
}

TEST(RecordTimelinesTest, ARecordBelongsToTheNewestTimelineStartingAtOrBeforeIt) {
  RecordTimelines t;
  EXPECT_EQ(t.Owner(5), 0);
  ASSERT_TRUE(t.Learn({kT0, 7, 0}));
  ASSERT_TRUE(t.Learn({kT1, 100, 100}));      // resumed at record 100
  ASSERT_TRUE(t.Learn({kT1 + 1, 130, 120}));  // resumed again, at 120
  EXPECT_EQ(t.latest(), kT1 + 1);
  EXPECT_EQ(t.latest_start(), 120);
  EXPECT_EQ(t.Owner(99), kT0);
  EXPECT_EQ(t.Owner(110), kT1);
  EXPECT_EQ(t.Owner(120), kT1 + 1);
  EXPECT_TRUE(t.Live({kT0, 99, 0}));
  EXPECT_FALSE(t.Live({kT0, 100, 0}));  // redone by the resume
  EXPECT_TRUE(t.Live({kT1, 119, 100}));
  EXPECT_FALSE(t.Live({kT1, 125, 100}));
  EXPECT_FALSE(t.Live({0, 3, 0}));  // unnumbered
}

TEST(RecordTimelinesTest, RejectsIdsThatCannotBeRecords) {
  RecordTimelines t;
  EXPECT_FALSE(t.Learn({0, 1, 0}));
  EXPECT_FALSE(t.Learn({-5, 1, 0}));
  EXPECT_FALSE(t.Learn({kT0, -1, 0}));
  EXPECT_FALSE(t.Learn({kT0, 3, 4}));  // starts after itself
  EXPECT_TRUE(t.Learn({kT0, 3, 0}));
  EXPECT_FALSE(t.Learn({kT0, 9, 2}));  // another start for a known timeline
  EXPECT_EQ(t.size(), 1u);
}

TEST(DescribeRangesTest, JoinsRuns) {
  EXPECT_EQ(DescribeRanges({1, 2, 3, 7, 9, 10}, 6), "1-3, 7, 9-10");
  EXPECT_EQ(DescribeRanges({4}, 9), "4, ...");
  EXPECT_EQ(DescribeRanges({}, 0), "");
}

TEST(CsvParseTest, QuotedFieldsAndCutOffLastLine) {
  const auto rows = ParseCsv("a,\"b,c\",\"say \"\"x\"\"\"\n1,\"two\nlines\",3\r\n4,5");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0], (CsvRow{"a", "b,c", "say \"x\""}));
  EXPECT_EQ(rows[1], (CsvRow{"1", "two\nlines", "3"}));
  EXPECT_EQ(rows[2], (CsvRow{"4", "5"}));
}

TEST(RecordRecorderTest, EachRecordOnceInCsvAndLogAndAcknowledged) {
  TempDir dir;
  LogRecorder recorder(Options(dir));
  auto ack = recorder.TakeAck(kNow, 0.0);  // the first one: nothing held yet
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->timeline, 0);
  EXPECT_FALSE(recorder.TakeAck(kNow, 0.5));  // nothing changed within the period
  for (int64_t r = 0; r < 3; ++r) Send(recorder, kEpisodeChannel, Numbered(r, r, kT0, 0));
  Send(recorder, kEvalChannel, NumberedEval(3, 3, kT0, 0));
  Send(recorder, kEpisodeChannel, Numbered(1, 1, kT0, 0));   // re-sent
  Send(recorder, kEvalChannel, NumberedEval(3, 3, kT0, 0));  // re-sent
  ack = recorder.TakeAck(kNow, 0.6);
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->run_id, "run");
  EXPECT_EQ(ack->timeline, kT0);
  EXPECT_EQ(ack->next_record, 4);
  EXPECT_EQ(ack->records, 4);
  // A gap: record 5 arrives before 4; the acknowledgement stops at the gap until 4 comes.
  Send(recorder, kEpisodeChannel, Numbered(5, 5, kT0, 0));
  EXPECT_EQ(recorder.ack_next(), 4);
  Send(recorder, kEpisodeChannel, Numbered(4, 4, kT0, 0));
  EXPECT_EQ(recorder.ack_next(), 6);
  EXPECT_TRUE(recorder.TakeAck(kNow, 0.7));
  EXPECT_TRUE(recorder.TakeAck(kNow, 1.8));  // and once a period with no change
  recorder.Close(1.0);
  EXPECT_EQ(Column(dir / "run/episodes.csv", "record"),
            (std::vector<std::string>{"0", "1", "2", "5", "4"}));
  EXPECT_EQ(Column(dir / "run/evaluation.csv", "record"), (std::vector<std::string>{"3"}));
  EXPECT_EQ(LogEvents(dir / "run", kEpisodeChannel), 5u);
  EXPECT_EQ(LogEvents(dir / "run", kEvalChannel), 1u);
  EXPECT_EQ(recorder.counters().Get("records"), 6);
  EXPECT_EQ(recorder.counters().Get("duplicates"), 2);
}

TEST(RecordRecorderTest, UnnumberedEpisodesAreKeptAsTheyCome) {
  TempDir dir;
  LogRecorder recorder(Options(dir));
  Send(recorder, kEpisodeChannel, testing::Episode("run", 0));
  Send(recorder, kEpisodeChannel, testing::Episode("run", 0));
  recorder.Close(1.0);
  EXPECT_EQ(ReadLines(dir / "run/episodes.csv").size(), 3u);
  EXPECT_EQ(recorder.counters().Get("duplicates"), 0);
}

TEST(RecordRecorderTest, BadRecordNumbersAreDroppedUnlogged) {
  TempDir dir;
  LogRecorder recorder(Options(dir));
  Send(recorder, kEpisodeChannel, Numbered(0, 3, kT0, 4));   // starts after itself
  Send(recorder, kEpisodeChannel, Numbered(0, -1, kT0, 0));  // negative
  Send(recorder, kEpisodeChannel, Numbered(0, 0, kNow + int64_t{2} * 86400000000, 0));  // future
  Send(recorder, kEpisodeChannel, Numbered(0, 0, kT0, 0));
  Send(recorder, kEpisodeChannel, Numbered(1, 1, kT0, 1));  // a second start for kT0
  recorder.Close(1.0);
  EXPECT_EQ(recorder.counters().Get("bad_record"), 4);
  EXPECT_EQ(Column(dir / "run/episodes.csv", "record"), (std::vector<std::string>{"0"}));
  EXPECT_EQ(LogEvents(dir / "run", kEpisodeChannel), 1u);
}

// A killed logger's successor reads what the folder holds: what it had is a duplicate, what it
// missed is written once, to the CSV and to the new log file.
TEST(RecordRecorderTest, RestartedRecorderContinuesWhereTheFolderStands) {
  TempDir dir;
  {
    LogRecorder first(Options(dir));
    for (int64_t r = 0; r < 4; ++r) Send(first, kEpisodeChannel, Numbered(r, r, kT0, 0));
    first.Close(1.0);
  }
  // The kill cut the last CSV line in half.
  const std::string csv = dir / "run/episodes.csv";
  std::filesystem::resize_file(csv, std::filesystem::file_size(csv) - 10);
  LogRecorder second(Options(dir));
  EXPECT_FALSE(second.startup_notes().empty());
  // Record 3's row was cut off (it is gone from the CSV) but its log event is whole.
  EXPECT_EQ(second.ack_next(), 3);
  auto ack = second.TakeAck(kNow, 0.0);
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->timeline, kT0);
  EXPECT_EQ(ack->next_record, 3);
  for (int64_t r = 1; r < 6; ++r) Send(second, kEpisodeChannel, Numbered(r, r, kT0, 0));
  second.Close(1.0);
  EXPECT_EQ(second.ack_next(), 6);
  EXPECT_EQ(second.counters().Get("duplicates"), 2);  // 1 and 2
  EXPECT_EQ(Column(csv, "record"), (std::vector<std::string>{"0", "1", "2", "3", "4", "5"}));
  EXPECT_EQ(LogEvents(dir / "run", kEpisodeChannel), 6u);  // 0-3 in .00, 4-5 in .01
  EXPECT_EQ(ReadEventLog(dir / "run/log.lcmlog.01").size(), 2u);
}

// A resumed agent (timeline kT1 from its checkpoint's record 3) redoes records 3 on: the rows
// the killed one published from 3 on leave episodes.csv, evaluation.csv and uncertainty.csv for
// the abandoned files; a late copy of one of them goes straight there.
// Learner statistics after `episodes` episodes, from the agent or the Bayes service.
training_stats_t Stats(int64_t episodes, const std::string& source) {
  training_stats_t s{};
  s.run_id = "run";
  s.source = source;
  s.algorithm = source == "agent" ? "sac" : "bayes";
  s.episode = episodes;
  return s;
}

TEST(RecordRecorderTest, ResumeMovesTheRowsItRedoesToAbandonedFiles) {
  TempDir dir;
  {
    LogRecorder before(Options(dir));
    for (int64_t r = 0; r < 3; ++r) Send(before, kEpisodeChannel, Numbered(r, r, kT0, 0));
    Send(before, kAgentTrainChannel, Stats(2, "agent"));
    Send(before, kBayesTrainChannel, Stats(2, "uncertainty"));
    Send(before, kEvalChannel, NumberedEval(3, 3, kT0, 0));
    Send(before, kEpisodeChannel, Numbered(3, 4, kT0, 0));
    Send(before, kAgentTrainChannel, Stats(4, "agent"));  // after the checkpoint at 3
    Send(before, kBayesTrainChannel, Stats(4, "uncertainty"));
    Send(before, kEpisodeChannel, Numbered(4, 5, kT0, 0));
    before.Close(1.0);
  }
  LogRecorder after(Options(dir));  // the resumed run's logger
  Send(after, kEvalChannel, NumberedEval(3, 3, kT1, 3));
  Send(after, kEpisodeChannel, Numbered(3, 4, kT1, 3));
  Send(after, kAgentTrainChannel, Stats(4, "agent"));    // the resumed agent's
  Send(after, kEpisodeChannel, Numbered(4, 5, kT0, 0));  // late copy from the killed agent
  Send(after, kEpisodeChannel, Numbered(4, 5, kT1, 3));
  after.Close(1.0);
  const std::string run = dir / "run";
  EXPECT_EQ(Column(run + "/episodes.csv", "episode"),
            (std::vector<std::string>{"0", "1", "2", "3", "4"}));
  EXPECT_EQ(Column(run + "/episodes.csv", "timeline"),
            (std::vector<std::string>{std::to_string(kT0), std::to_string(kT0), std::to_string(kT0),
                                      std::to_string(kT1), std::to_string(kT1)}));
  EXPECT_EQ(Column(run + "/evaluation.csv", "timeline"),
            (std::vector<std::string>{std::to_string(kT1)}));
  EXPECT_EQ(Column(run + "/uncertainty.csv", "record"),
            (std::vector<std::string>{"0", "1", "2", "4", "5"}));
  EXPECT_EQ(Column(run + "/abandoned_episodes.csv", "record"),
            (std::vector<std::string>{"4", "5"}));
  EXPECT_EQ(Column(run + "/abandoned_evaluation.csv", "record"), (std::vector<std::string>{"3"}));
  // training.csv: the agent's rows up to the resumed 3 episodes and the resumed agent's; the
  // service's rows all stay (it is not rolled back).
  EXPECT_EQ(Column(run + "/training.csv", "channel"),
            (std::vector<std::string>{kAgentTrainChannel, kBayesTrainChannel, kBayesTrainChannel,
                                      kAgentTrainChannel}));
  EXPECT_EQ(Column(run + "/training.csv", "episode"),
            (std::vector<std::string>{"2", "2", "4", "4"}));
  EXPECT_EQ(Column(run + "/abandoned_training.csv", "channel"),
            (std::vector<std::string>{kAgentTrainChannel}));
  EXPECT_EQ(Column(run + "/abandoned_training.csv", "episode"), (std::vector<std::string>{"4"}));
  EXPECT_EQ(after.counters().Get("abandoned"), 3);
  EXPECT_EQ(after.counters().Get("duplicates"), 1);  // the late copy: logged and moved before
  EXPECT_EQ(after.ack_next(), 6);
  EXPECT_EQ(after.TakeAck(kNow, 0.0)->timeline, kT1);

  const RecordAudit audit = AuditRunRecords(run, "run", {6, 0, 5});
  EXPECT_TRUE(audit.ok()) << audit.Describe();
  EXPECT_EQ(audit.abandoned, 3);
  EXPECT_EQ(audit.log.live, 6);  // the log keeps both timelines; the rule picks the live ones

  // A third logger finds the rows in place and nothing more to move.
  LogRecorder again(Options(dir));
  Send(again, kEpisodeChannel, Numbered(4, 5, kT1, 3));
  again.Close(1.0);
  EXPECT_EQ(again.counters().Get("duplicates"), 1);
  EXPECT_EQ(again.counters().Get("abandoned"), 0);
  EXPECT_EQ(Column(run + "/abandoned_episodes.csv", "record").size(), 2u);
}

TEST(RecordRecorderTest, ACsvOfAnotherLayoutIsMovedAside) {
  TempDir dir;
  std::filesystem::create_directories(dir / "run");
  std::ofstream(dir / "run/episodes.csv") << "utime,run_id,episode\n1,run,0\n";
  LogRecorder recorder(Options(dir));
  EXPECT_EQ(ReadLines(dir / "run/episodes.legacy.csv"),
            (std::vector<std::string>{"utime,run_id,episode", "1,run,0"}));
  EXPECT_EQ(ReadLines(dir / "run/episodes.csv").size(), 1u);  // a fresh header
  ASSERT_FALSE(recorder.startup_notes().empty());
  EXPECT_NE(recorder.startup_notes()[0].find("legacy"), std::string::npos);
}

TEST(RecordAuditTest, NamesMissingAndDuplicatedRecords) {
  TempDir dir;
  {
    LogRecorder recorder(Options(dir));
    for (int64_t r = 0; r < 10; ++r) {
      if (r < 4 || r > 6) Send(recorder, kEpisodeChannel, Numbered(r, r, kT0, 0));
    }
    recorder.Close(1.0);
  }
  RecordAudit audit = AuditRunRecords(dir / "run", "run", {10, 0, 10});
  EXPECT_FALSE(audit.ok());
  EXPECT_EQ(audit.csv.missing, (std::vector<int64_t>{4, 5, 6}));
  EXPECT_EQ(audit.log.missing_count, 3);
  EXPECT_EQ(audit.missing_episodes, (std::vector<int64_t>{4, 5, 6}));
  EXPECT_NE(audit.Describe().find("7 of the 10 training episodes (missing 4-6)"), std::string::npos)
      << audit.Describe();
  EXPECT_NE(audit.Describe().find("log.lcmlog holds 7 of 10 records (missing records 4-6)"),
            std::string::npos)
      << audit.Describe();
  // More records than the agent counted are a mismatch too.
  EXPECT_FALSE(AuditRunRecords(dir / "run", "run", {3, 0, 3}).ok());

  // A duplicate row that a writer without de-duplication would leave.
  std::ofstream(dir / "run/episodes.csv", std::ios::app)
      << ReadLines(dir / "run/episodes.csv")[1] << "\n";
  audit = AuditRunRecords(dir / "run", "run", {10, 0, 10});
  EXPECT_EQ(audit.csv.duplicates, 1);
  EXPECT_EQ(audit.duplicate_episodes, 1);
  EXPECT_NE(audit.Describe().find("1 unmarked duplicate rows"), std::string::npos);
}

TEST(RecordAuditTest, ReadsTheAgentsCount) {
  TempDir dir;
  std::ofstream(dir / "records.json")
      << R"({"records": 12, "first_episode": 2, "episodes": 10, "timeline": 5})";
  const auto e = ReadRecordExpectation(dir / "records.json");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->records, 12);
  EXPECT_EQ(e->first_episode, 2);
  EXPECT_EQ(e->episodes, 10);
  std::ofstream(dir / "bad.json") << R"({"records": "x"})";
  EXPECT_FALSE(ReadRecordExpectation(dir / "bad.json"));
  EXPECT_FALSE(ReadRecordExpectation(dir / "missing.json"));
}

}  // namespace
}  // namespace bdrl::logger
