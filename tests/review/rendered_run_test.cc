// The review of videos as bdrl-render makes them: RenderWorker renders three moving FetchReach
// episodes (OSMesa, the overlay on) into a run folder with its index.csv; the index reads back
// with the rows' uncertainties, the contact sheet's thumbnails are the videos' own first,
// middle and last frames, and the reel holds all their frames.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "render_service/render_worker.h"
#include "review/contact_sheet.h"
#include "review/reel.h"
#include "review/video_review.h"
#include "sim_service/fetch_env.h"
#include "support/video_run.h"

namespace bdrl::review {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;

constexpr int kWidth = 64, kHeight = 48;

// A FetchReach episode of `steps` steps with the gripper driven along +x, so its frames differ.
sim::RecordedEpisode MovingReach(int64_t episode, int evaluation, int eval_episode, int steps,
                                 double u_model) {
  sim::FetchEnv env(sim::TaskId::kReach);
  env.Reset(5);
  sim::RecordedEpisode e;
  e.run_id = "rendered";
  e.episode = episode;
  e.evaluation = evaluation;
  e.eval_episode = eval_episode;
  e.seed = 5;
  e.task = sim::TaskId::kReach;
  e.algorithm = "sac";
  const double action[sim::kActionDim] = {1.0, 0.3, 0.5, 0.0};
  for (int t = 0; t <= steps; ++t) {
    sim::EpisodeFrame f;
    if (t > 0) {
      const sim::StepResult r = env.Step(action);
      f.reward = r.reward;
      f.success = r.success;
    }
    f.qpos.resize(static_cast<size_t>(env.nq()));
    env.GetQpos(f.qpos.data());
    f.desired_goal = env.desired_goal();
    f.step = t;
    f.uncertainty = {u_model, 0.1, 0.2};
    e.frames.push_back(f);
  }
  return e;
}

// Frame `index` of a video, decoded by the ffmpeg program.
std::vector<uint8_t> FfmpegFrame(const fs::path& mp4, int index) {
  int status = 0;
  const std::string raw = RunCommand("ffmpeg -v error -i '" + mp4.string() +
                                         "' -vf 'select=eq(n\\," + std::to_string(index) +
                                         ")' -fps_mode passthrough -frames:v 1 -f rawvideo "
                                         "-pix_fmt rgb24 -",
                                     &status);
  EXPECT_EQ(status, 0);
  return std::vector<uint8_t>(raw.begin(), raw.end());
}

double MeanAbsDiff(const RgbImage& sheet, int x0, int y0, const std::vector<uint8_t>& frame) {
  double sum = 0;
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      for (int c = 0; c < 3; ++c) {
        sum += std::abs(int{sheet.at(x0 + x, y0 + y)[c]} -
                        int{frame[(static_cast<size_t>(y) * kWidth + x) * 3 + c]});
      }
    }
  }
  return sum / (kWidth * kHeight * 3);
}

TEST(RenderedRunTest, SheetAndReelOfRenderedEpisodes) {
  const char* tmp = std::getenv("TEST_TMPDIR");
  const fs::path out = fs::path(tmp != nullptr ? tmp : fs::temp_directory_path()) /
                       ("bdrl_rendered_run_test_" + std::to_string(getpid()));
  fs::remove_all(out);
  sim::RenderWorkerOptions options;
  options.out_dir = out.string();
  options.nice = 0;
  options.render.width = kWidth;
  options.render.height = kHeight;
  {
    sim::RenderWorker worker(options);
    worker.Start();
    ASSERT_TRUE(worker.Submit(MovingReach(0, 0, 0, 6, 0.1)));
    ASSERT_TRUE(worker.Submit(MovingReach(10, 1, 0, 8, 0.3)));
    ASSERT_TRUE(worker.Submit(MovingReach(10, 1, 1, 5, 0.2)));
    CounterSet counters;
    size_t videos = 0;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (videos < 3 && counters.Get("render_error") == 0) {
      ASSERT_LT(std::chrono::steady_clock::now(), until) << "the videos were not rendered";
      videos += worker.TakeVideos(&counters).size();
      std::this_thread::sleep_for(std::chrono::milliseconds(2));  // poll
    }
    ASSERT_EQ(counters.Get("render_error"), 0);
    worker.Stop();
  }

  const VideoIndexTable table = LoadVideoIndex(out / "rendered");
  ASSERT_EQ(table.rows.size(), 3u);
  Selection s;
  s.sort = SortKey::kUModel;
  const std::vector<VideoIndexRow> chosen = SelectRows(table.rows, s);
  ASSERT_EQ(chosen.size(), 3u);
  EXPECT_EQ(chosen[0].file, "eval001_after000010_ep00_env0.mp4");
  EXPECT_EQ(chosen[1].file, "eval001_after000010_ep01_env0.mp4");
  EXPECT_EQ(chosen[2].file, "train_ep000000_env0.mp4");
  EXPECT_EQ(chosen[0].frames, 9);
  EXPECT_NEAR(chosen[0].mean_u_model, 0.3, 1e-6);

  ContactSheetOptions sheet_options;
  sheet_options.thumb_width = kWidth;
  const ContactSheet sheet = MakeContactSheet(chosen, table.videos_dir, sheet_options);
  ASSERT_EQ(sheet.image.width, 3 * kWidth + 4 * 8);
  ASSERT_EQ(sheet.image.height, 8 + 3 * (22 + kHeight + 8));
  for (int r = 0; r < 3; ++r) {
    const fs::path mp4 = table.videos_dir / chosen[static_cast<size_t>(r)].file;
    const int n = chosen[static_cast<size_t>(r)].frames;
    const std::vector<int> shown = {0, (n - 1) / 2, n - 1};
    std::vector<std::vector<uint8_t>> frames;
    for (int f : shown) frames.push_back(FfmpegFrame(mp4, f));
    for (const auto& f : frames) ASSERT_EQ(f.size(), static_cast<size_t>(kWidth) * kHeight * 3);
    for (int k = 0; k < 3; ++k) {
      const int x = 8 + k * (kWidth + 8), y = 8 + r * (22 + kHeight + 8) + 22;
      const double own = MeanAbsDiff(sheet.image, x, y, frames[static_cast<size_t>(k)]);
      EXPECT_LT(own, 1.0) << "row " << r << " thumb " << k;
      for (int other = 0; other < 3; ++other) {
        if (other == k) continue;
        EXPECT_LT(own, MeanAbsDiff(sheet.image, x, y, frames[static_cast<size_t>(other)]))
            << "row " << r << " thumb " << k << " looks more like frame " << shown[other];
      }
    }
  }

  const fs::path reel_path = out / "reel.mp4";
  const Reel reel = WriteReel(chosen, table.videos_dir, reel_path.string());
  EXPECT_EQ(reel.frames, 9 + 6 + 7);
  int status = 0;
  const std::string probe = RunCommand(
      "ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames "
      "-of csv=p=0 '" +
          reel_path.string() + "'",
      &status);
  EXPECT_EQ(status, 0);
  EXPECT_EQ(std::atoi(probe.c_str()), 22);
  fs::remove_all(out);
}

}  // namespace
}  // namespace bdrl::review
