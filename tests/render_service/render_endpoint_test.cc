// RenderEndpoint over the in-process memq:// LCM provider: SIM_STATE messages of a recorded
// episode become one MP4 announced on RENDER_VIDEO; undecodable, invalid and broken input is
// counted on the worker and never rendered.
#include "render_service/render_endpoint.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "bdrl/video_t.hpp"
#include "sim_service/sim_protocol.h"
#include "support/recorded_states.h"

namespace bdrl::sim {
namespace {

namespace fs = std::filesystem;

class RenderEndpointTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("bdrl_render_endpoint_test_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    options_.out_dir = dir_.string();
    options_.nice = 0;
    options_.render.width = 64;
    options_.render.height = 64;
    bus_.Subscribe<video_t>(kRenderVideoChannel,
                            [this](const std::string&, const video_t& v) { videos_.push_back(v); });
  }
  void TearDown() override { fs::remove_all(dir_); }

  // States 0..last_step of one FetchReach episode of "ep run", as bdrl-sim records them.
  std::vector<sim_state_t> Episode(int64_t episode, int last_step) {
    return testing::RecordedReachStates("ep run", episode, last_step);
  }

  // Handles traffic and publishes videos until `count` arrived or 60 s passed.
  void PumpUntilVideos(RenderEndpoint& endpoint, size_t count) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (videos_.size() < count && std::chrono::steady_clock::now() < until) {
      bus_.Handle(5);
      endpoint.PublishVideos(&counters_);
      bus_.Handle(0);
    }
  }

  fs::path dir_;
  RenderWorkerOptions options_;
  LcmBus bus_{"memq://"};
  std::vector<video_t> videos_;
  CounterSet counters_;
};

TEST_F(RenderEndpointTest, RecordedEpisodeBecomesAnnouncedVideo) {
  RenderWorker worker(options_);
  RenderEndpoint endpoint(worker, bus_);
  worker.Start();
  for (const sim_state_t& s : Episode(3, 4)) bus_.Publish(kSimStateChannel, s);
  PumpUntilVideos(endpoint, 1);
  ASSERT_EQ(videos_.size(), 1u);
  EXPECT_EQ(videos_[0].run_id, "ep run");
  EXPECT_EQ(videos_[0].episode, 3);
  EXPECT_EQ(videos_[0].env_id, 1);
  EXPECT_EQ(videos_[0].num_frames, 5);
  EXPECT_EQ(videos_[0].path, (dir_ / "ep_run" / "videos" / "train_ep000003_env1.mp4").string());
  EXPECT_TRUE(fs::is_regular_file(videos_[0].path));
  EXPECT_EQ(counters_.Get("episodes_rendered"), 1);
  EXPECT_EQ(counters_.Get("frames"), 5);
  // One index row, for that episode.
  std::ifstream index(dir_ / "ep_run" / "videos" / "index.csv");
  std::vector<std::string> lines;
  for (std::string line; std::getline(index, line);) lines.push_back(line);
  EXPECT_EQ(lines, (std::vector<std::string>{
                       kVideoIndexHeader, "train_ep000003_env1.mp4,train,3,0,0,1,0,-4,5,0,0,0,0"}));
}

TEST_F(RenderEndpointTest, AnotherRunsEpisodesAreCountedNotRendered) {
  RenderWorker worker(options_);
  RenderEndpoint endpoint(worker, bus_, "my run");
  worker.Start();
  for (const sim_state_t& s : Episode(3, 4)) bus_.Publish(kSimStateChannel, s);  // "ep run"
  std::vector<sim_state_t> mine = Episode(4, 4);
  for (sim_state_t& s : mine) s.run_id = "my run";
  for (const sim_state_t& s : mine) bus_.Publish(kSimStateChannel, s);
  PumpUntilVideos(endpoint, 1);
  ASSERT_EQ(videos_.size(), 1u);
  EXPECT_EQ(videos_[0].run_id, "my run");
  EXPECT_EQ(videos_[0].episode, 4);
  EXPECT_EQ(counters_.Get("foreign_run"), 5);
  EXPECT_FALSE(fs::exists(dir_ / "ep_run"));
}

TEST_F(RenderEndpointTest, BadInputIsCountedNotRendered) {
  RenderWorker worker(options_);  // not started: anything submitted would stay queued
  RenderEndpoint endpoint(worker, bus_);
  const uint8_t garbage[3] = {1, 2, 3};
  bus_.PublishRaw(kSimStateChannel, garbage, 3);
  std::vector<sim_state_t> states = Episode(4, 3);
  states[0].task = "NoSuchTask";  // bad_state, so the episode is joined late
  for (const sim_state_t& s : states) bus_.Publish(kSimStateChannel, s);
  std::vector<sim_state_t> gap = Episode(5, 3);
  gap.erase(gap.begin() + 2);  // a missed step
  for (const sim_state_t& s : gap) bus_.Publish(kSimStateChannel, s);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (counters_.Get("decode_error") + counters_.Get("bad_state") +
                 counters_.Get("incomplete_episodes") <
             4 &&
         std::chrono::steady_clock::now() < until) {
    bus_.Handle(5);
    endpoint.PublishVideos(&counters_);
  }
  EXPECT_EQ(counters_.Get("decode_error"), 1);
  EXPECT_EQ(counters_.Get("bad_state"), 1);
  EXPECT_EQ(counters_.Get("incomplete_episodes"), 2);
  worker.Stop();
  endpoint.PublishVideos(&counters_);
  EXPECT_EQ(counters_.Get("episodes_dropped"), 0);  // nothing complete reached the queue
  EXPECT_TRUE(videos_.empty());
}

}  // namespace
}  // namespace bdrl::sim
