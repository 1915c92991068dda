// The contact sheet of a real run folder, written as PNG and decoded back by the ffmpeg program
// (libavcodec's PNG decoder): its size follows the layout (one row per chosen video, three
// frames each), and each thumbnail shows the first, middle and last frame of its row's video.
#include "review/contact_sheet.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "review/image.h"
#include "support/video_run.h"

namespace bdrl::review {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;
using testing::RunRows;
using testing::TestColor;
using testing::VideoRun;

struct Decoded {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
};

Decoded DecodePng(const fs::path& png) {
  int status = 0;
  const std::string size = RunCommand(
      "ffprobe -v error -select_streams v:0 -show_entries stream=width,height -of csv=p=0:s=x '" +
          png.string() + "'",
      &status);
  EXPECT_EQ(status, 0) << "ffprobe failed on " << png;
  Decoded d;
  if (std::sscanf(size.c_str(), "%dx%d", &d.width, &d.height) != 2) return d;
  const std::string raw =
      RunCommand("ffmpeg -v error -i '" + png.string() + "' -f rawvideo -pix_fmt rgb24 -", &status);
  EXPECT_EQ(status, 0) << "ffmpeg failed on " << png;
  d.rgb.assign(raw.begin(), raw.end());
  return d;
}

// Mean of each channel over the w x h rectangle at (x0, y0).
std::array<double, 3> Mean(const Decoded& d, int x0, int y0, int w, int h) {
  std::array<double, 3> sum{0, 0, 0};
  for (int y = y0; y < y0 + h; ++y) {
    for (int x = x0; x < x0 + w; ++x) {
      for (int c = 0; c < 3; ++c) sum[c] += d.rgb[(static_cast<size_t>(y) * d.width + x) * 3 + c];
    }
  }
  for (double& s : sum) s /= w * h;
  return sum;
}

::testing::AssertionResult Near(const std::array<double, 3>& got, TestColor want, double tol,
                                const std::string& where) {
  const double d =
      std::max({std::abs(got[0] - want.r), std::abs(got[1] - want.g), std::abs(got[2] - want.b)});
  if (d <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << where << ": (" << got[0] << ", " << got[1] << ", " << got[2] << ") is not (" << want.r
         << ", " << want.g << ", " << want.b << ")";
}

class ContactSheetTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { run_ = new VideoRun("contact_sheet_test"); }
  static void TearDownTestSuite() {
    delete run_;
    run_ = nullptr;
  }
  static VideoRun* run_;
};
VideoRun* ContactSheetTest::run_ = nullptr;

TEST_F(ContactSheetTest, RowsShowFirstMiddleAndLastFrameOfEachChosenVideo) {
  const VideoIndexTable table = LoadVideoIndex(run_->dir());
  Selection s;
  s.sort = SortKey::kFailures;
  s.limit = 3;
  const std::vector<VideoIndexRow> chosen = SelectRows(table.rows, s);  // videos 2, 0, 3
  ContactSheetOptions options;
  options.thumb_width = testing::kRunWidth;  // 1:1, so the pixels are the decoded frames'
  const ContactSheet sheet = MakeContactSheet(chosen, table.videos_dir, options);
  const fs::path png = run_->dir() / "sheet.png";
  WritePng(png.string(), sheet.image);

  const Decoded d = DecodePng(png);
  // 3 * 64 + 4 * 8 across; 8 + 3 * (caption 22 + 48 + 8) down.
  ASSERT_EQ(d.width, 224);
  ASSERT_EQ(d.height, 242);
  ASSERT_EQ(d.rgb.size(), 224u * 242 * 3);
  EXPECT_TRUE(sheet.warnings.empty());

  const int videos[3] = {2, 0, 3};
  const std::vector<VideoIndexRow> rows = RunRows();
  for (int r = 0; r < 3; ++r) {
    const int v = videos[r];
    const int n = rows[static_cast<size_t>(v)].frames;
    const int want_frames[3] = {0, (n - 1) / 2, n - 1};
    EXPECT_EQ(sheet.frames[static_cast<size_t>(r)],
              (std::array<int, 3>{want_frames[0], want_frames[1], want_frames[2]}));
    for (int k = 0; k < 3; ++k) {
      const int x = 8 + k * 72, y = 8 + r * 78 + 22;
      const std::string where = "row " + std::to_string(r) + " thumb " + std::to_string(k);
      // Inner parts of the two halves, clear of the chroma blur at the split.
      EXPECT_TRUE(Near(Mean(d, x + 4, y + 4, 22, 40), testing::VideoColor(v), 12, where + " left"));
      EXPECT_TRUE(Near(Mean(d, x + 38, y + 4, 22, 40), testing::FrameColor(want_frames[k]), 12,
                       where + " right"));
    }
    // The caption band holds light text.
    const std::array<double, 3> band = Mean(d, 8, 8 + r * 78, 200, 22);
    EXPECT_GT(band[0], 48.5) << "row " << r << " caption band has no text";
  }
}

TEST_F(ContactSheetTest, ScaledThumbnailsKeepTheAspectRatio) {
  const VideoIndexTable table = LoadVideoIndex(run_->dir());
  Selection s;
  AddFilter("kind=eval", &s);
  const std::vector<VideoIndexRow> chosen = SelectRows(table.rows, s);  // videos 1, 3, 4
  ContactSheetOptions options;
  options.thumb_width = 32;
  const ContactSheet sheet = MakeContactSheet(chosen, table.videos_dir, options);
  const fs::path png = run_->dir() / "small.png";
  WritePng(png.string(), sheet.image);
  const Decoded d = DecodePng(png);
  EXPECT_EQ(sheet.thumb_height, 24);
  ASSERT_EQ(d.width, 3 * 32 + 4 * 8);
  ASSERT_EQ(d.height, 8 + 3 * (22 + 24 + 8));
  // Last frame of video 4 (frame 3), row 2.
  const int x = 8 + 2 * 40, y = 8 + 2 * 54 + 22;
  EXPECT_TRUE(Near(Mean(d, x + 3, y + 3, 10, 18), testing::VideoColor(4), 14, "left"));
  EXPECT_TRUE(Near(Mean(d, x + 19, y + 3, 10, 18), testing::FrameColor(3), 14, "right"));
}

TEST(ContactSheetEmptyTest, NoRowsIsAnError) {
  EXPECT_THROW(MakeContactSheet({}, "/nonexistent", ContactSheetOptions{}), std::invalid_argument);
}

TEST(PngTest, EncodesWhatTheDecoderReadsBack) {
  RgbImage image(7, 5);
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 7; ++x) {
      uint8_t* p = image.at(x, y);
      p[0] = static_cast<uint8_t>(30 * x);
      p[1] = static_cast<uint8_t>(50 * y);
      p[2] = static_cast<uint8_t>(x * y);
    }
  }
  const fs::path png =
      fs::temp_directory_path() / ("bdrl_png_test_" + std::to_string(getpid()) + ".png");
  WritePng(png.string(), image);
  const Decoded d = DecodePng(png);
  fs::remove(png);
  EXPECT_EQ(d.width, 7);
  EXPECT_EQ(d.height, 5);
  EXPECT_EQ(d.rgb, image.pixels);
}

}  // namespace
}  // namespace bdrl::review
