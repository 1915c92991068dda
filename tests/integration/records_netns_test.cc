// No fault loses or duplicates an episode record silently: short SAC FetchReach runs (150
// episodes, an evaluation of 10 episodes every 50 and at the end) under bdrl-launch in a private
// network namespace, with a fault injected mid-run.
//  - bdrl-logger stopped (SIGSTOP) for most of the run, then continued: its socket buffer
//    overflowed meanwhile, and the agent re-sends what the logger's acknowledgements show
//    missing, so episodes.csv, evaluation.csv and the event log hold every record exactly once
//    and the launcher reports the run complete.
//  - bdrl-logger killed (SIGKILL) and restarted by the launcher: the same, nothing lost.
//  - bdrl-agent killed (SIGKILL) after a checkpoint, then `bdrl-launch --resume`: the episodes
//    the killed agent published after its checkpoint are redone; their first rows leave
//    episodes.csv for abandoned_episodes.csv, so no episode is there twice.
//  - bdrl-logger stopped to the end (hang detection off): the launcher does not report the run
//    complete, names the missing episodes and exits with kRecordsShortExit.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>

#include "logger/csv_writer.h"
#include "logger/record_ledger.h"
#include "support/launched_run.h"

namespace bdrl {
namespace {

const std::string kLaunch = BDRL_BINARY_DIR "/launcher/bdrl-launch";
const std::string kConfig = BDRL_SOURCE_DIR "/configs/sac_her_reach.yaml";

constexpr int kEpisodes = 150;
// Evaluations at 50 and 100 (eval_every; none after the last batch) and the final one, 10
// episodes each; a record per episode and one per evaluation result.
constexpr int kEvaluations = 3;
constexpr int kEvalEpisodes = 10;
constexpr int64_t kRecords = kEpisodes + kEvaluations * (kEvalEpisodes + 1);
constexpr int kRecordsShortExit = 4;  // launcher/launch_run.h

struct Row {
  int64_t episode = 0, record = 0, timeline = 0;
  bool evaluation = false;
};

using testing::ReadFile;

std::vector<Row> ReadRows(const std::string& path) {
  std::vector<logger::CsvRow> rows = logger::ParseCsv(ReadFile(path));
  std::vector<Row> out;
  if (rows.empty()) return out;
  const auto& header = rows.front();
  const auto col = [&](const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    EXPECT_NE(it, header.end()) << name << " in " << path;
    return static_cast<size_t>(it - header.begin());
  };
  const size_t record = col("record"), timeline = col("timeline");
  const bool episodes = std::find(header.begin(), header.end(), "evaluation") != header.end();
  for (size_t i = 1; i < rows.size(); ++i) {
    const auto& r = rows[i];
    Row row;
    row.record = std::stoll(r.at(record));
    row.timeline = std::stoll(r.at(timeline));
    row.episode = std::stoll(r.at(col("episode")));
    row.evaluation = episodes && r.at(col("evaluation")) == "1";
    out.push_back(row);
  }
  return out;
}

class RecordsNetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    BDRL_SKIP_WITHOUT_NETNS();
    runs_ = ::testing::TempDir() + "/records_netns_runs";
    std::filesystem::remove_all(runs_);
  }

  // bdrl-launch on a 150-episode run with a small update budget (a few seconds of training on an
  // idle machine), checkpoints every 50 episodes; `extra` goes on the command line.
  testing::LaunchedRun& Launch(const std::string& run, const std::vector<std::string>& extra) {
    run_ = run;
    launched_ = std::make_unique<testing::LaunchedRun>(runs_, run);
    std::vector<std::string> args{"--no-render"};
    args.insert(args.end(), extra.begin(), extra.end());
    args = testing::ShortRunArgs(kConfig, kEpisodes, 50, kEvalEpisodes, 50, "0.05", args);
    launched_->Start(kLaunch, args);
    return *launched_;
  }

  // The only pid of a service of the launched run (-1 before it beat).
  int Pid(const std::string& service) {
    EXPECT_EQ(launched_->PidCount(service), 1u) << service;
    return launched_->Pid(service);
  }

  std::string Dir() const { return runs_ + "/" + run_; }

  nlohmann::json RecordsJson() { return nlohmann::json::parse(ReadFile(Dir() + "/records.json")); }

  // Every training episode and every evaluation episode once in episodes.csv, every evaluation
  // result once in evaluation.csv, every record once among them and once in the event log.
  void ExpectEveryRecordOnce() {
    const std::vector<Row> episodes = ReadRows(Dir() + "/episodes.csv");
    const std::vector<Row> evaluations = ReadRows(Dir() + "/evaluation.csv");
    std::map<int64_t, int> training;
    int evaluation_episodes = 0;
    std::map<int64_t, int> records;
    for (const Row& r : episodes) {
      if (r.evaluation) {
        ++evaluation_episodes;
      } else {
        ++training[r.episode];
      }
      ++records[r.record];
    }
    for (const Row& r : evaluations) ++records[r.record];
    EXPECT_EQ(training.size(), static_cast<size_t>(kEpisodes));
    for (int64_t k = 0; k < kEpisodes; ++k) {
      EXPECT_EQ(training[k], 1) << "training episode " << k << " in episodes.csv";
    }
    EXPECT_EQ(evaluation_episodes, kEvaluations * kEvalEpisodes);
    EXPECT_EQ(evaluations.size(), static_cast<size_t>(kEvaluations));
    EXPECT_EQ(records.size(), static_cast<size_t>(kRecords));
    for (int64_t k = 0; k < kRecords; ++k) EXPECT_EQ(records[k], 1) << "record " << k;

    // The event log keeps what it received, a resumed run's abandoned records too; those are
    // the records of a timeline that a later one starts at or before.
    const std::vector<logger::RecordEntry> log =
        logger::ReadLogRecords(Dir() + "/log.lcmlog", run_);
    logger::RecordTimelines timelines;
    for (const auto& e : log) EXPECT_TRUE(timelines.Learn(e.id));
    std::map<int64_t, int> logged;
    log_abandoned_ = 0;
    for (const auto& e : log) {
      if (timelines.Live(e.id)) {
        ++logged[e.id.record];
      } else {
        ++log_abandoned_;
      }
    }
    EXPECT_EQ(logged.size(), static_cast<size_t>(kRecords));
    for (int64_t k = 0; k < kRecords; ++k) {
      EXPECT_EQ(logged[k], 1) << "record " << k << " in the log";
    }

    const nlohmann::json count = RecordsJson();
    EXPECT_EQ(count.at("records"), kRecords);
    EXPECT_EQ(count.at("unacknowledged"), "");
  }

  void ExpectComplete(int rc) {
    EXPECT_EQ(rc, 0);
    EXPECT_NE(ReadFile(Dir() + "/logs/launch.log")
                  .find("complete (summary.json written; " + std::to_string(kRecords) +
                        " records, each once in the CSVs and the event log"),
              std::string::npos)
        << ReadFile(Dir() + "/logs/launch.log");
  }

  std::string runs_, run_;
  std::unique_ptr<testing::LaunchedRun> launched_;
  int64_t log_abandoned_ = 0;  // records of abandoned timelines in the event log
};

TEST_F(RecordsNetnsTest, StoppedLoggerCatchesUpAfterSigcont) {
  // Hang detection off for this long a pause: the same logger process is to come back.
  testing::LaunchedRun& run = Launch("paused", {"--hang-timeout", "300"});
  ASSERT_TRUE(run.WaitForEpisode(10)) << "the run did not reach episode 10";
  const int logger = Pid("bdrl-logger");
  ASSERT_EQ(kill(logger, SIGSTOP), 0);
  // Most of the run, and two evaluations, while the logger is stopped: more traffic than its
  // socket buffer holds (without the re-sending, episodes.csv lacks about 40 episodes).
  const bool reached = run.WaitForEpisode(140);
  ASSERT_EQ(kill(logger, SIGCONT), 0);
  ASSERT_TRUE(reached) << "the run did not reach episode 140";
  ExpectComplete(run.WaitForExit());
  ExpectEveryRecordOnce();
  EXPECT_EQ(log_abandoned_, 0);
  EXPECT_EQ(run.PidCount("bdrl-logger"), 1u) << "the logger was restarted";
  EXPECT_GT(RecordsJson().at("resent"), 0) << "nothing was missing: the pause proved nothing";
}

TEST_F(RecordsNetnsTest, KilledLoggerLosesNothing) {
  testing::LaunchedRun& run = Launch("killed_logger", {"--restart-delay", "3"});
  ASSERT_TRUE(run.WaitForEpisode(60));
  ASSERT_EQ(kill(Pid("bdrl-logger"), SIGKILL), 0);
  ASSERT_TRUE(run.HandleUntil([&] { return run.PidCount("bdrl-logger") >= 2; }, 60.0))
      << "bdrl-logger was not restarted";
  ExpectComplete(run.WaitForExit());
  ExpectEveryRecordOnce();
  EXPECT_NE(ReadFile(Dir() + "/logs/launch.log").find("restarted bdrl-logger"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(Dir() + "/log.lcmlog.01"));  // the second logger's file
  EXPECT_GT(RecordsJson().at("resent"), 0);
}

TEST_F(RecordsNetnsTest, ResumeAfterAKilledAgentLeavesNoUnmarkedDuplicates) {
  testing::LaunchedRun& run = Launch("resumed", {});
  ASSERT_TRUE(run.WaitForEpisode(60));  // past the checkpoint at 50
  ASSERT_EQ(kill(Pid("bdrl-agent"), SIGKILL), 0);
  EXPECT_EQ(run.WaitForExit(), 128 + SIGKILL);
  const std::vector<Row> before = ReadRows(Dir() + "/episodes.csv");
  ASSERT_FALSE(before.empty());
  const int64_t killed_timeline = before.front().timeline;
  int64_t last_before = 0;
  for (const Row& r : before) {
    if (!r.evaluation) last_before = std::max(last_before, r.episode);
  }
  ASSERT_GE(last_before, 52) << "nothing published after the checkpoint at 50";

  testing::LaunchedRun resumed(runs_, run_, /*keep=*/true);
  resumed.Start(kLaunch, {"--no-dashboard", "--no-render", "--resume", Dir()});
  ExpectComplete(resumed.WaitForExit());
  ExpectEveryRecordOnce();
  // The killed agent's episodes from its checkpoint on are marked: moved to
  // abandoned_episodes.csv with its timeline, all of them.
  const std::vector<Row> abandoned = ReadRows(Dir() + "/abandoned_episodes.csv");
  // The same records in the log, where the killed agent's timeline marks them.
  EXPECT_EQ(log_abandoned_, static_cast<int64_t>(abandoned.size()));
  std::set<int64_t> abandoned_training;
  for (const Row& r : abandoned) {
    EXPECT_EQ(r.timeline, killed_timeline);
    EXPECT_GE(r.episode, 50);
    if (!r.evaluation) abandoned_training.insert(r.episode);
  }
  for (int64_t k = 50; k <= last_before; ++k) {
    EXPECT_EQ(abandoned_training.count(k), 1u) << "episode " << k << " not in the abandoned rows";
  }
  const nlohmann::json count = RecordsJson();
  EXPECT_EQ(count.at("timeline_start"), 50 + kEvalEpisodes + 1);  // the checkpoint's records
  EXPECT_GT(count.at("timeline"), killed_timeline);
  for (const Row& r : ReadRows(Dir() + "/episodes.csv")) {
    EXPECT_EQ(r.timeline, r.record < 61 ? killed_timeline : count.at("timeline").get<int64_t>());
  }
  EXPECT_NE(ReadFile(Dir() + "/logs/launch.log").find("rows of abandoned timelines"),
            std::string::npos);
}

TEST_F(RecordsNetnsTest, LoggerStoppedToTheEndIsNotComplete) {
  // Hang detection off, so no restart rescues the logger; a short wait for its acknowledgements.
  testing::LaunchedRun& run = Launch("short", {"--hang-timeout", "0", "--record-drain", "3"});
  ASSERT_TRUE(run.WaitForEpisode(40));
  ASSERT_EQ(kill(Pid("bdrl-logger"), SIGSTOP), 0);
  EXPECT_EQ(run.WaitForExit(), kRecordsShortExit);
  const std::string log = ReadFile(Dir() + "/logs/launch.log");
  EXPECT_TRUE(std::filesystem::exists(Dir() + "/summary.json"));  // the agent finished
  EXPECT_EQ(log.find("complete (summary.json"), std::string::npos) << log;
  EXPECT_NE(log.find("NOT complete: records short: episodes.csv holds"), std::string::npos) << log;
  EXPECT_NE(log.find("training episodes (missing "), std::string::npos) << log;
  EXPECT_NE(log.find("-149)"), std::string::npos) << log;  // the end of the run is missing
  EXPECT_NE(RecordsJson().at("unacknowledged"), "");
}

}  // namespace
}  // namespace bdrl
