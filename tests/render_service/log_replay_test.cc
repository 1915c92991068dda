// SubmitMissingVideos: the recorded episodes of a run's LCM log that videos/index.csv lacks are
// rendered again, each once; indexed ones, another run's states, messages that fail the run's tag
// and incomplete episodes are not; a video file a killed renderer left half-written is replaced;
// an identity logged twice (a resumed run) with one video gets its second.
#include "render_service/log_replay.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bdrl/sim_state_t.hpp"
#include "common/message_tag.h"
#include "lcmtypes/lcm_validate.h"
#include "logger/event_log.h"
#include "sim_service/sim_protocol.h"
#include "support/recorded_states.h"

namespace bdrl::sim {
namespace {

namespace fs = std::filesystem;

class LogReplayTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("bdrl_log_replay_test_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    run_dir_ = dir_ / "ep_run";
    fs::create_directories(run_dir_ / "videos");
    options_.out_dir = dir_.string();
    options_.nice = 0;
    options_.max_queue = 64;
    options_.render.width = 64;
    options_.render.height = 48;
    key_.assign(kRunKeyBytes, 7);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Appends the states to the log as bdrl-logger keeps them: the wire bytes, tag trailer
  // included (made with `key`).
  void Log(logger::EventLogWriter& log, const std::vector<sim_state_t>& states,
           const std::vector<uint8_t>& key) {
    MessageTagger tagger(key);
    for (const sim_state_t& s : states) {
      const int size = s.getEncodedSize();
      std::vector<uint8_t> bytes(static_cast<size_t>(size) + lcm_wire::kTagTrailerBytes);
      ASSERT_EQ(s.encode(bytes.data(), 0, size), size);
      tagger.AppendTrailer(kSimStateChannel, bytes.data(), static_cast<size_t>(size));
      ASSERT_TRUE(log.Write(1, kSimStateChannel, bytes.data(), bytes.size()));
    }
  }

  LogReplayStats Replay() {
    RenderWorker worker(options_);
    worker.Start();
    const LogReplayStats stats = SubmitMissingVideos(run_dir_, "ep run", key_, worker, dir_);
    worker.Finish();
    CounterSet counters;
    made_ += worker.TakeVideos(&counters).size();
    return stats;
  }

  std::vector<std::string> IndexedFiles() {
    const VideoIndex index(run_dir_ / "videos" / "index.csv");
    return {index.files().begin(), index.files().end()};
  }

  fs::path dir_, run_dir_;
  RenderWorkerOptions options_;
  std::vector<uint8_t> key_;
  size_t made_ = 0;
};

TEST_F(LogReplayTest, RendersWhatTheIndexLacksAndNothingElse) {
  {
    logger::EventLogWriter log((run_dir_ / "log.lcmlog").string());
    Log(log, testing::RecordedReachStates("ep run", 3, 4), key_);
    Log(log, testing::RecordedReachStates("other run", 9, 4), key_);  // another run's
    Log(log, testing::RecordedReachStates("ep run", 5, 4),
        std::vector<uint8_t>(kRunKeyBytes, 8));  // forged
    Log(log, testing::RecordedReachStates("ep run", 4, 4), key_);
    Log(log, testing::RecordedReachStates("ep run", 6, 2, /*complete=*/false),
        key_);  // the agent died mid-episode
    log.Flush(0.0);
  }
  // Episode 3 has its video; episode 4's file is what a killed renderer left half-written.
  VideoIndex index(run_dir_ / "videos" / "index.csv");
  RecordedEpisode three;
  three.run_id = "ep run";
  three.env_id = 1;
  three.episode = 3;
  ASSERT_TRUE(index.Append(MakeIndexRow("train_ep000003_env1.mp4", three, 5, false, -4.0)));
  std::ofstream(run_dir_ / "videos" / "train_ep000004_env1.mp4") << "half";

  const LogReplayStats stats = Replay();
  EXPECT_EQ(stats.episodes, 2);
  EXPECT_EQ(stats.already_indexed, 1);
  EXPECT_EQ(stats.submitted, 1);
  EXPECT_EQ(stats.foreign_run, 5);
  EXPECT_EQ(stats.bad_tag, 5);
  EXPECT_EQ(stats.incomplete, 1);
  EXPECT_EQ(made_, 1u);
  const fs::path four = run_dir_ / "videos" / "train_ep000004_env1.mp4";
  ASSERT_TRUE(fs::exists(four));
  EXPECT_GT(fs::file_size(four), 100u);  // an MP4, not the half-written bytes
  std::ifstream mp4(four, std::ios::binary);
  std::string head(8, '\0');
  mp4.read(head.data(), 8);
  EXPECT_EQ(head.substr(4, 4), "ftyp");
  EXPECT_FALSE(fs::exists(run_dir_ / "videos" / "train_ep000004_env1_2.mp4"));
  EXPECT_EQ(IndexedFiles(),
            (std::vector<std::string>{"train_ep000003_env1.mp4", "train_ep000004_env1.mp4"}));

  // Again: everything has its video, nothing is rendered.
  const LogReplayStats again = Replay();
  EXPECT_EQ(again.episodes, 2);
  EXPECT_EQ(again.already_indexed, 2);
  EXPECT_EQ(again.submitted, 0);
  EXPECT_EQ(made_, 1u);
}

TEST_F(LogReplayTest, AnEpisodeLoggedTwiceWithOneVideoGetsItsSecond) {
  {
    // A resumed run redid episode 4: the log holds it twice, in two files of the rotation.
    logger::EventLogWriter first((run_dir_ / "log.lcmlog").string());
    Log(first, testing::RecordedReachStates("ep run", 4, 3), key_);
  }
  {
    logger::EventLogWriter second((run_dir_ / "log.lcmlog").string());
    Log(second, testing::RecordedReachStates("ep run", 4, 3), key_);
  }
  ASSERT_EQ(Replay().submitted, 2);
  EXPECT_EQ(IndexedFiles(),
            (std::vector<std::string>{"train_ep000004_env1.mp4", "train_ep000004_env1_2.mp4"}));
  fs::remove(run_dir_ / "videos" / "train_ep000004_env1_2.mp4");
  {
    // The index without the second row: only the second occurrence is made again.
    std::ofstream(run_dir_ / "videos" / "index.csv")
        << kVideoIndexHeader << "\n"
        << "train_ep000004_env1.mp4,train,4,0,0,1,0,-3,4,0,0,0,0\n";
  }
  const LogReplayStats stats = Replay();
  EXPECT_EQ(stats.already_indexed, 1);
  EXPECT_EQ(stats.submitted, 1);
  EXPECT_TRUE(fs::exists(run_dir_ / "videos" / "train_ep000004_env1_2.mp4"));
}

TEST_F(LogReplayTest, NoLogIsAnError) {
  RenderWorker worker(options_);
  EXPECT_THROW(SubmitMissingVideos(run_dir_, "ep run", key_, worker, dir_), std::runtime_error);
}

}  // namespace
}  // namespace bdrl::sim
