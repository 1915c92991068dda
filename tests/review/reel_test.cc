// The reel of a real run folder: it decodes (ffprobe, counting by decoding) to the sum of the
// chosen videos' frames at their size, in the chosen order.
#include "review/reel.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "support/video_run.h"

namespace bdrl::review {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;
using testing::VideoRun;

class ReelTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { run_ = new VideoRun("reel_test"); }
  static void TearDownTestSuite() {
    delete run_;
    run_ = nullptr;
  }
  static VideoRun* run_;
};
VideoRun* ReelTest::run_ = nullptr;

// Mean of the left half's green channel of frame `index` (decoded with the ffmpeg program).
double LeftGreen(const fs::path& mp4, int index) {
  int status = 0;
  const std::string raw = RunCommand("ffmpeg -v error -i '" + mp4.string() +
                                         "' -vf 'select=eq(n\\," + std::to_string(index) +
                                         ")' -fps_mode passthrough -frames:v 1 -f rawvideo "
                                         "-pix_fmt rgb24 -",
                                     &status);
  EXPECT_EQ(status, 0);
  if (raw.size() != static_cast<size_t>(testing::kRunWidth) * testing::kRunHeight * 3) return -1;
  double sum = 0;
  int n = 0;
  for (int y = 4; y < testing::kRunHeight - 4; ++y) {
    for (int x = 4; x < testing::kRunWidth / 2 - 6; ++x) {
      sum += static_cast<uint8_t>(raw[(static_cast<size_t>(y) * testing::kRunWidth + x) * 3 + 1]);
      ++n;
    }
  }
  return sum / n;
}

TEST_F(ReelTest, HoldsEveryFrameOfTheChosenVideosInOrder) {
  const VideoIndexTable table = LoadVideoIndex(run_->dir());
  Selection s;
  s.sort = SortKey::kLastEval;
  AddFilter("kind=eval", &s);
  const std::vector<VideoIndexRow> chosen = SelectRows(table.rows, s);  // videos 3, 4, 1
  ASSERT_EQ(chosen.size(), 3u);
  const fs::path mp4 = run_->dir() / "reel.mp4";
  const Reel reel = WriteReel(chosen, table.videos_dir, mp4.string());
  EXPECT_EQ(reel.frames, 8 + 4 + 7);
  EXPECT_TRUE(reel.warnings.empty());
  EXPECT_FALSE(fs::exists(mp4.string() + ".part"));

  int status = 0;
  const std::string probe = RunCommand(
      "ffprobe -v error -count_frames -select_streams v:0 -show_entries "
      "stream=width,height,nb_read_frames -of csv=p=0 '" +
          mp4.string() + "'",
      &status);
  ASSERT_EQ(status, 0);
  int width = 0, height = 0, frames = 0;
  ASSERT_EQ(std::sscanf(probe.c_str(), "%d,%d,%d", &width, &height, &frames), 3) << probe;
  EXPECT_EQ(width, testing::kRunWidth);
  EXPECT_EQ(height, testing::kRunHeight);
  EXPECT_EQ(frames, 19);
  // Video 3 is yellow (220, 220, 40) on the left, video 4 magenta (200, 40, 200), video 1
  // green (40, 200, 40): frames 0-7, 8-11, 12-18.
  EXPECT_NEAR(LeftGreen(mp4, 0), 220, 15);
  EXPECT_NEAR(LeftGreen(mp4, 7), 220, 15);
  EXPECT_NEAR(LeftGreen(mp4, 8), 40, 15);
  EXPECT_NEAR(LeftGreen(mp4, 11), 40, 15);
  EXPECT_NEAR(LeftGreen(mp4, 12), 200, 15);
  EXPECT_NEAR(LeftGreen(mp4, 18), 200, 15);
}

TEST_F(ReelTest, AVideoThatDoesNotDecodeLeavesNoReel) {
  const VideoIndexTable table = LoadVideoIndex(run_->dir());
  const fs::path broken = run_->dir() / "broken";
  fs::create_directories(broken);
  for (const VideoIndexRow& row : table.rows)
    fs::copy_file(table.videos_dir / row.file, broken / row.file);
  // The second video cut to its first 100 bytes: no decodable stream.
  fs::resize_file(broken / table.rows[1].file, 100);
  const fs::path mp4 = run_->dir() / "broken_reel.mp4";
  EXPECT_THROW(WriteReel({table.rows[0], table.rows[1]}, broken, mp4.string()), std::runtime_error);
  EXPECT_FALSE(fs::exists(mp4));
  EXPECT_FALSE(fs::exists(mp4.string() + ".part"));
}

}  // namespace
}  // namespace bdrl::review
