// RenderWorker: video paths from run ids, the bounded queue (drops counted whole, queued
// episodes dropped on Stop), and a real episode rendered to an MP4 on the worker thread, with
// its video_t and counters; a broken episode is a render_error, not a crash.
#include "render_service/render_worker.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <deque>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "sim_service/fetch_env.h"

namespace bdrl::sim {
namespace {

namespace fs = std::filesystem;

// A short FetchReach episode at rest: steps 0..steps, the arm where Reset put it.
RecordedEpisode ReachEpisode(const std::string& run, int64_t episode, int steps) {
  FetchEnv env(TaskId::kReach);
  env.Reset(3);
  RecordedEpisode e;
  e.run_id = run;
  e.env_id = 2;
  e.episode = episode;
  e.seed = 3;
  e.task = TaskId::kReach;
  for (int t = 0; t <= steps; ++t) {
    EpisodeFrame f;
    f.qpos.resize(static_cast<size_t>(env.nq()));
    env.GetQpos(f.qpos.data());
    f.desired_goal = env.desired_goal();
    f.step = t;
    f.reward = t == 0 ? 0.0 : -1.0;
    e.frames.push_back(f);
  }
  return e;
}

class RenderWorkerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("bdrl_render_worker_test_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    options_.out_dir = dir_.string();
    options_.nice = 0;
    options_.render.width = 64;
    options_.render.height = 48;
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Takes videos until `count` have arrived or 60 s have passed.
  std::vector<video_t> WaitForVideos(RenderWorker& worker, size_t count, CounterSet* counters) {
    std::vector<video_t> videos;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (videos.size() < count && std::chrono::steady_clock::now() < until) {
      for (video_t& v : worker.TakeVideos(counters)) videos.push_back(v);
      if (counters->Get("render_error") > 0) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));  // poll
    }
    return videos;
  }

  fs::path dir_;
  RenderWorkerOptions options_;
};

TEST(VideoPathTest, RunIdBecomesASafePathComponent) {
  EXPECT_EQ(SafeName("push-sac_1.2"), "push-sac_1.2");
  EXPECT_EQ(SafeName("a/b c"), "a_b_c");
  EXPECT_EQ(SafeName(""), "unnamed");
  EXPECT_EQ(SafeName(".."), "_");
  RecordedEpisode e;
  e.run_id = "r/1";
  e.episode = 40;
  e.env_id = 3;
  EXPECT_EQ(VideoPath("/runs", e), fs::path("/runs/r_1/videos/train_ep000040_env3.mp4"));
  EXPECT_TRUE(VideoPath("rel", e).is_absolute());
}

TEST_F(RenderWorkerTest, CountersInHeartbeatOrder) {
  RenderWorker worker(options_);
  CounterSet counters;
  EXPECT_TRUE(worker.TakeVideos(&counters).empty());
  EXPECT_EQ(counters.names(),
            (std::vector<std::string>{"episodes_rendered", "frames", "episodes_dropped",
                                      "incomplete_episodes", "decode_error", "bad_state",
                                      "render_error"}));
  worker.Count("bad_state");
  worker.Count("incomplete_episodes", 2);
  worker.TakeVideos(&counters);
  EXPECT_EQ(counters.Get("bad_state"), 1);
  EXPECT_EQ(counters.Get("incomplete_episodes"), 2);
}

TEST_F(RenderWorkerTest, FullQueueDropsWholeEpisodesAndStopDropsTheQueued) {
  options_.max_queue = 2;
  RenderWorker worker(options_);  // not started: nothing leaves the queue
  RecordedEpisode e = ReachEpisode("run", 0, 1);
  EXPECT_TRUE(worker.Submit(e));
  EXPECT_TRUE(worker.Submit(e));
  EXPECT_FALSE(worker.Submit(e));
  CounterSet counters;
  worker.TakeVideos(&counters);
  EXPECT_EQ(counters.Get("episodes_dropped"), 1);
  worker.Stop();
  EXPECT_FALSE(worker.Submit(e));
  EXPECT_TRUE(worker.TakeVideos(&counters).empty());
  EXPECT_EQ(counters.Get("episodes_dropped"), 4);  // 1 refused, 2 discarded, 1 after Stop
  EXPECT_EQ(counters.Get("episodes_rendered"), 0);
  EXPECT_FALSE(fs::exists(dir_));
}

TEST_F(RenderWorkerTest, RendersAnEpisodeToAnMp4) {
  RenderWorker worker(options_);
  worker.Start();
  ASSERT_TRUE(worker.Submit(ReachEpisode("reach run", 7, 4)));
  CounterSet counters;
  const std::vector<video_t> videos = WaitForVideos(worker, 1, &counters);
  ASSERT_EQ(videos.size(), 1u);
  const video_t& v = videos[0];
  const fs::path expected = dir_ / "reach_run" / "videos" / "train_ep000007_env2.mp4";
  EXPECT_EQ(v.path, expected.string());
  EXPECT_TRUE(fs::is_regular_file(expected));
  EXPECT_GT(fs::file_size(expected), 0u);
  EXPECT_FALSE(fs::exists(expected.string() + ".part"));
  EXPECT_EQ(v.run_id, "reach run");
  EXPECT_EQ(v.episode, 7);
  EXPECT_EQ(v.env_id, 2);
  EXPECT_EQ(v.num_frames, 5);
  EXPECT_EQ(v.width, 64);
  EXPECT_EQ(v.height, 48);
  EXPECT_EQ(v.fps, options_.video.fps);
  EXPECT_DOUBLE_EQ(v.episode_return, -4.0);
  EXPECT_FALSE(v.success);
  EXPECT_GT(v.utime, 0);
  EXPECT_EQ(counters.Get("episodes_rendered"), 1);
  EXPECT_EQ(counters.Get("frames"), 5);
  EXPECT_EQ(counters.Get("render_error"), 0);
  worker.Stop();
}

TEST_F(RenderWorkerTest, BadEpisodeIsARenderErrorAndTheWorkerGoesOn) {
  RenderWorker worker(options_);
  worker.Start();
  RecordedEpisode bad = ReachEpisode("run", 1, 2);
  bad.frames[1].qpos.pop_back();  // not the model's nq
  ASSERT_TRUE(worker.Submit(bad));
  ASSERT_TRUE(worker.Submit(ReachEpisode("run", 2, 2)));
  CounterSet counters;
  std::vector<video_t> videos;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (videos.empty() && std::chrono::steady_clock::now() < until) {
    for (video_t& v : worker.TakeVideos(&counters)) videos.push_back(v);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));  // poll
  }
  ASSERT_EQ(videos.size(), 1u);
  EXPECT_EQ(videos[0].episode, 2);
  EXPECT_EQ(counters.Get("render_error"), 1);
  EXPECT_EQ(counters.Get("episodes_rendered"), 1);
  EXPECT_FALSE(fs::exists(dir_ / "run" / "videos" / "train_ep000001_env2.mp4"));
  worker.Stop();
}

}  // namespace
}  // namespace bdrl::sim
