// LogRecorder and the CSV tables: columns, row counts, the run filter, the self-test channel,
// decode errors, and the flush at every episode end.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "logger/csv_writer.h"
#include "logger/event_log.h"
#include "logger/log_recorder.h"
#include "logger/run_filter.h"
#include "tests/logger/messages.h"
#include "tests/logger/temp_dir.h"

namespace bdrl::logger {
namespace {

using testing::Encode;
using testing::TempDir;

std::vector<std::string> ReadLines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string Header(const std::string& path) {
  const auto lines = ReadLines(path);
  return lines.empty() ? "" : lines[0];
}

template <typename Msg>
void Send(LogRecorder& recorder, const std::string& channel, const Msg& msg, double now_s) {
  const auto bytes = Encode(msg);
  recorder.OnMessage(channel, bytes.data(), bytes.size(), 1700000000000000, now_s);
}

TEST(CsvTest, QuotesFieldsThatNeedIt) {
  EXPECT_EQ(CsvEscape("plain"), "plain");
  EXPECT_EQ(CsvEscape("a,b"), "\"a,b\"");
  EXPECT_EQ(CsvEscape("say \"hi\""), "\"say \"\"hi\"\"\"");
}

TEST(CsvTest, RowOfWrongWidthThrows) {
  TempDir dir;
  CsvTable table(dir / "t.csv", {"a", "b"});
  EXPECT_THROW(table.AddRow({"1"}), std::invalid_argument);
  table.AddRow({"1", "2"});
  table.Flush();
  EXPECT_EQ(ReadLines(dir / "t.csv"), (std::vector<std::string>{"a,b", "1,2"}));
}

TEST(LogRecorderTest, WritesLogAndCsvsWithHeadersAndRowCounts) {
  TempDir dir;
  LogRecorderOptions options;
  options.run_dir = dir / "run";
  {
    LogRecorder recorder(options);
    for (int i = 0; i < 12; ++i) Send(recorder, kEpisodeChannel, testing::Episode("r1", i), 0.0);
    auto evaluation_episode = testing::Episode("r1", 12);
    evaluation_episode.evaluation = true;
    Send(recorder, kEpisodeChannel, evaluation_episode, 0.0);
    Send(recorder, kAgentTrainChannel, testing::Training("r1", "agent", 5), 0.0);
    Send(recorder, kBayesTrainChannel, testing::Training("r1", "uncertainty", 5), 0.0);
    Send(recorder, kEvalChannel, testing::Evaluation("r1", 10), 0.0);
    Send(recorder, "HEARTBEAT", testing::Beat("bdrl-sim", "envs 0-3", "r1", 0), 0.0);
    recorder.Close(1.0);
    EXPECT_EQ(recorder.counters().Get("events"), 17);
  }
  const std::string run = dir / "run";
  EXPECT_EQ(ReadLines(run + "/episodes.csv").size(), 1u + 13u);
  EXPECT_EQ(ReadLines(run + "/uncertainty.csv").size(), 1u + 12u);  // evaluation left out
  EXPECT_EQ(ReadLines(run + "/training.csv").size(), 1u + 2u);
  EXPECT_EQ(ReadLines(run + "/evaluation.csv").size(), 1u + 1u);
  EXPECT_EQ(Header(run + "/episodes.csv"),
            "utime,run_id,task,algorithm,bayes,seed,episode,env_id,evaluation,episode_return,"
            "success,length,env_steps,wall_time_s,mean_u_model,mean_u_aleatoric,mean_u_reward,"
            "bayes_action_fraction,grasped_start,bayes_q_gap,bayes_rank_corr,bayes_replaced_random,"
            "bayes_replaced_noise,record,timeline,timeline_start");
  EXPECT_EQ(Header(run + "/uncertainty.csv"),
            "utime,run_id,episode,env_id,env_steps,mean_u_model,mean_u_aleatoric,mean_u_reward,"
            "bayes_action_fraction,record,timeline,timeline_start");
  EXPECT_EQ(Header(run + "/evaluation.csv"),
            "utime,run_id,episode,env_steps,num_episodes,success_rate,mean_return,std_return,"
            "record,timeline,timeline_start");
  EXPECT_EQ(Header(run + "/training.csv"),
            "utime,run_id,channel,source,algorithm,episode,env_steps,updates,actor_loss,"
            "critic_loss,mean_q,alpha,entropy,updates_per_s,env_steps_per_s,bayes_action_loss,"
            "bayes_return_loss,acceptance_rate,degraded_steps,bayes_reference_u_model");
  EXPECT_EQ(ReadLines(run + "/episodes.csv")[4].rfind(
                "1700000000300000,r1,FetchPush,sac,1,7,3,3,0,-47,0,50,200,2,", 0),
            0u);
  EXPECT_EQ(ReadEventLog(run + "/log.lcmlog.00").size(), 17u);
}

TEST(LogRecorderTest, EpisodeEndIsOnDiskAtOnce) {
  TempDir dir;
  LogRecorderOptions options;
  options.run_dir = dir / "run";
  LogRecorder recorder(options);
  recorder.Tick(0.0);  // first flush
  Send(recorder, "HEARTBEAT", testing::Beat("bdrl-sim", "a", "r1", 0), 0.1);
  EXPECT_EQ(ReadEventLog(recorder.log().current_path()).size(), 0u);  // still buffered
  Send(recorder, kEpisodeChannel, testing::Episode("r1", 0), 0.2);
  EXPECT_EQ(ReadEventLog(recorder.log().current_path()).size(), 2u);
  EXPECT_EQ(ReadLines(dir / "run/episodes.csv").size(), 2u);
  Send(recorder, "HEARTBEAT", testing::Beat("bdrl-sim", "a", "r1", 1), 0.3);
  recorder.Tick(0.5);
  EXPECT_EQ(ReadEventLog(recorder.log().current_path()).size(), 2u);
  recorder.Tick(1.3);  // a second after the last flush
  EXPECT_EQ(ReadEventLog(recorder.log().current_path()).size(), 3u);
}

TEST(LogRecorderTest, RunFilterSelfTestAndDecodeErrors) {
  TempDir dir;
  LogRecorderOptions options;
  options.run_dir = dir / "run";
  options.run_id = "mine";
  LogRecorder recorder(options);
  Send(recorder, kEpisodeChannel, testing::Episode("mine", 0), 0.0);
  Send(recorder, kEpisodeChannel, testing::Episode("other", 0), 0.0);
  Send(recorder, "HEARTBEAT", testing::Beat("bdrl-sim", "shared", "", 0), 0.0);
  Send(recorder, "HEARTBEAT", testing::Beat("bdrl-agent", "x", "other", 0), 0.0);
  const std::string text = "lcm self test";
  recorder.OnMessage(kSelfTestChannel, text.data(), text.size(), 0, 0.0);
  recorder.OnMessage("CAMERA_mine", text.data(), text.size(), 0, 0.0);  // suffixed channel
  const std::vector<uint8_t> garbage(40, 0x5A);
  recorder.OnMessage(kEpisodeChannel, garbage.data(), garbage.size(), 0, 0.0);
  recorder.Close(1.0);
  EXPECT_EQ(recorder.counters().Get("filtered"), 2);
  EXPECT_EQ(recorder.counters().Get("decode_error"), 1);
  const auto events = ReadEventLog(recorder.log().current_path());
  ASSERT_EQ(events.size(), 4u);  // mine, shared beat, suffixed channel, garbage (kept raw)
  for (const auto& e : events) EXPECT_NE(e.channel, kSelfTestChannel);
  EXPECT_EQ(ReadLines(dir / "run/episodes.csv").size(), 2u);
}

TEST(RunFilterTest, PeeksTheRunIdOfEveryBdrlType) {
  EXPECT_EQ(PeekRunId(Encode(testing::Episode("abc", 1)).data(),
                      Encode(testing::Episode("abc", 1)).size()),
            "abc");
  const auto video = Encode(testing::Video("v", 1, "/x.mp4"));
  EXPECT_EQ(PeekRunId(video.data(), video.size()), "v");
  const std::vector<uint8_t> other(64, 1);
  EXPECT_FALSE(PeekRunId(other.data(), other.size()));
  EXPECT_FALSE(PeekRunId(video.data(), 10));
}

// A bdrl message whose run id cannot be read (its length is INT32_MIN) is not this run's: it
// is dropped unlogged and counted, and never reaches a decoder.
TEST(RunFilterTest, UnreadableRunIdIsDroppedNotKept) {
  auto bytes = Encode(testing::Episode("mine", 0));
  const uint8_t hostile[4] = {0x80, 0, 0, 0};  // the run_id length at byte 16: INT32_MIN
  std::copy(hostile, hostile + 4, bytes.begin() + 16);
  EXPECT_FALSE(PeekRunId(bytes.data(), bytes.size()));
  EXPECT_EQ(MatchRun("mine", kEpisodeChannel, bytes.data(), bytes.size()), RunMatch::kUnreadable);
  EXPECT_EQ(MatchRun("", kEpisodeChannel, bytes.data(), bytes.size()), RunMatch::kUnreadable);
  EXPECT_EQ(MatchRun("mine", "X_mine", bytes.data(), bytes.size()), RunMatch::kUnreadable);
  EXPECT_FALSE(BelongsToRun("mine", kEpisodeChannel, bytes.data(), bytes.size()));
  auto trailing = Encode(testing::Episode("mine", 0));
  trailing.push_back(0);
  EXPECT_EQ(MatchRun("mine", kEpisodeChannel, trailing.data(), trailing.size()),
            RunMatch::kUnreadable);
  const auto other = Encode(testing::Episode("other", 0));
  EXPECT_EQ(MatchRun("mine", kEpisodeChannel, other.data(), other.size()), RunMatch::kOtherRun);

  TempDir dir;
  LogRecorderOptions options;
  options.run_dir = dir / "run";
  options.run_id = "mine";
  LogRecorder recorder(options);
  recorder.OnMessage(kEpisodeChannel, bytes.data(), bytes.size(), 0, 0.0);
  recorder.OnMessage(kAgentTrainChannel, bytes.data(), bytes.size(), 0, 0.0);
  Send(recorder, kEpisodeChannel, testing::Episode("mine", 1), 0.0);
  recorder.Close(1.0);
  EXPECT_EQ(recorder.counters().Get("decode_error"), 2);
  EXPECT_EQ(recorder.counters().Get("filtered"), 0);
  EXPECT_EQ(ReadEventLog(recorder.log().current_path()).size(), 1u);
  EXPECT_EQ(ReadLines(dir / "run/episodes.csv").size(), 2u);
}

}  // namespace
}  // namespace bdrl::logger
