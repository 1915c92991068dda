// bdrl-review and scripts/review.sh on a real run folder: the table, the written files and
// their printed paths, --open without a display, and the exit status and message of a
// malformed index and of bad options.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "support/video_run.h"

namespace bdrl::review {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;
using testing::RunRows;
using testing::VideoRun;

const std::string kReview = BDRL_BINARY_DIR "/review/bdrl-review";

std::vector<std::string> Lines(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

bool Has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

class ReviewCommandTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { run_ = new VideoRun("review_command_test"); }
  static void TearDownTestSuite() {
    delete run_;
    run_ = nullptr;
  }
  // The command with no display, stderr to stdout.
  static std::string Review(const std::string& args, int* status,
                            const std::string& program = kReview) {
    return RunCommand("env -u DISPLAY -u WAYLAND_DISPLAY " + program + " " + args + " 2>&1",
                      status);
  }
  static VideoRun* run_;
};
VideoRun* ReviewCommandTest::run_ = nullptr;

TEST_F(ReviewCommandTest, PrintsTheSortedTable) {
  int status = -1;
  const std::vector<std::string> lines =
      Lines(Review(run_->dir().string() + " --sort u_reward", &status));
  ASSERT_EQ(status, 0);
  // A title line, the header, one line per video.
  ASSERT_EQ(lines.size(), 2 + RunRows().size());
  EXPECT_TRUE(Has(lines[0], "5 videos, 5 shown")) << lines[0];
  const int want[5] = {1, 4, 3, 0, 2};
  for (int i = 0; i < 5; ++i) {
    EXPECT_TRUE(
        Has(lines[static_cast<size_t>(i) + 2], RunRows()[static_cast<size_t>(want[i])].file))
        << lines[static_cast<size_t>(i) + 2];
  }
}

TEST_F(ReviewCommandTest, WritesTheSheetAndTheReelAndPrintsWhere) {
  const fs::path sheet = run_->dir() / "cmd_sheet.png", reel = run_->dir() / "cmd_reel.mp4";
  int status = -1;
  const std::string out =
      Review(run_->dir().string() +
                 " --sort failures --filter kind=train --limit 1 "
                 "--contact-sheet " +
                 sheet.string() + " --reel " + reel.string() + " --thumb-width 32 --open",
             &status);
  ASSERT_EQ(status, 0) << out;
  EXPECT_TRUE(Has(out, "5 videos, 1 shown")) << out;
  EXPECT_TRUE(Has(out, "contact sheet (1 videos, 128x62): " + sheet.string() +
                           " (not opened: no display or no viewer)"))
      << out;
  EXPECT_TRUE(Has(out, "reel (1 videos, 6 frames")) << out;
  EXPECT_TRUE(Has(out, reel.string())) << out;
  EXPECT_TRUE(fs::file_size(sheet) > 0);
  EXPECT_TRUE(fs::file_size(reel) > 0);
}

TEST_F(ReviewCommandTest, TheScriptRunsTheCommand) {
  int status = -1;
  const std::string out =
      Review(run_->dir().string() + " --filter kind=eval", &status,
             "BDRL_BUILD_DIR=" BDRL_BINARY_DIR " " BDRL_SOURCE_DIR "/scripts/review.sh");
  ASSERT_EQ(status, 0) << out;
  EXPECT_TRUE(Has(out, "5 videos, 3 shown")) << out;
}

TEST_F(ReviewCommandTest, RefusesAMalformedIndexAndBadOptions) {
  const fs::path dir = run_->dir() / "bad";
  fs::create_directories(dir);
  for (const auto& entry : fs::directory_iterator(run_->videos())) {
    if (entry.path().extension() == ".mp4")
      fs::copy_file(entry.path(), dir / entry.path().filename());
  }
  std::ifstream in(run_->index());
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  lines[2].replace(lines[2].find(",eval,"), 6, ",evil,");
  std::ofstream out(dir / "index.csv");
  for (const std::string& line : lines) out << line << '\n';
  out.close();
  int status = -1;
  const std::string message = Review(dir.string(), &status);
  EXPECT_EQ(status, 1);
  EXPECT_TRUE(Has(message, "index.csv line 3, column kind: 'evil' is not train or eval"))
      << message;

  EXPECT_TRUE(Has(Review(run_->dir().string() + " --sort size", &status), "--sort size"));
  EXPECT_EQ(status, 2);
  Review(run_->dir().string() + " --filter kind=all", &status);
  EXPECT_EQ(status, 2);
  // An output may not replace one of the run's videos.
  const std::string clobber = Review(
      run_->dir().string() + " --reel " + (run_->videos() / RunRows()[0].file).string(), &status);
  EXPECT_EQ(status, 1);
  EXPECT_TRUE(Has(clobber, "is one of the run's videos")) << clobber;
  // Training videos all failed: nothing to draw.
  const std::string none =
      Review(run_->dir().string() + " --filter kind=train --filter success=1 --contact-sheet " +
                 (run_->dir() / "none.png").string(),
             &status);
  EXPECT_EQ(status, 1);
  EXPECT_TRUE(Has(none, "no video chosen, nothing to write")) << none;
  EXPECT_FALSE(fs::exists(run_->dir() / "none.png"));
}

}  // namespace
}  // namespace bdrl::review
