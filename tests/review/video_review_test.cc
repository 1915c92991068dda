// videos/index.csv read back from a real run folder: every row becomes one table line, the
// sort orders, filters and limit pick the rows they say, and a malformed index or a missing
// video is refused with the line and column named.
#include "review/video_review.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "support/video_run.h"

namespace bdrl::review {
namespace {

namespace fs = std::filesystem;
using testing::RunRows;
using testing::VideoRun;

std::vector<int> Order(const std::vector<VideoIndexRow>& chosen) {
  const std::vector<VideoIndexRow> all = RunRows();
  std::vector<int> order;
  for (const VideoIndexRow& row : chosen) {
    for (size_t i = 0; i < all.size(); ++i) {
      if (all[i].file == row.file) order.push_back(static_cast<int>(i));
    }
  }
  return order;
}

class VideoReviewTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { run_ = new VideoRun("video_review_test"); }
  static void TearDownTestSuite() {
    delete run_;
    run_ = nullptr;
  }

  std::vector<int> Sorted(const std::string& key) {
    Selection s;
    s.sort = ParseSortKey(key);
    return Order(SelectRows(LoadVideoIndex(run_->dir()).rows, s));
  }

  static VideoRun* run_;
};
VideoRun* VideoReviewTest::run_ = nullptr;

TEST_F(VideoReviewTest, ReadsEveryRowOfTheIndex) {
  const VideoIndexTable table = LoadVideoIndex(run_->dir());
  const std::vector<VideoIndexRow> want = RunRows();
  ASSERT_EQ(table.rows.size(), want.size());
  EXPECT_TRUE(table.warnings.empty());
  EXPECT_EQ(table.videos_dir, run_->videos());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(table.rows[i].file, want[i].file);
    EXPECT_EQ(table.rows[i].id.evaluation, want[i].id.evaluation);
    EXPECT_EQ(table.rows[i].id.eval_episode, want[i].id.eval_episode);
    EXPECT_EQ(table.rows[i].id.episode, want[i].id.episode);
    EXPECT_EQ(table.rows[i].id.env_id, want[i].id.env_id);
    EXPECT_EQ(table.rows[i].success, want[i].success);
    EXPECT_DOUBLE_EQ(table.rows[i].episode_return, want[i].episode_return);
    EXPECT_EQ(table.rows[i].frames, want[i].frames);
    EXPECT_DOUBLE_EQ(table.rows[i].mean_u_model, want[i].mean_u_model);
    EXPECT_DOUBLE_EQ(table.rows[i].mean_u_aleatoric, want[i].mean_u_aleatoric);
    EXPECT_DOUBLE_EQ(table.rows[i].mean_u_reward, want[i].mean_u_reward);
  }
  // The videos folder itself works as the argument too.
  EXPECT_EQ(LoadVideoIndex(run_->videos()).rows.size(), want.size());
}

TEST_F(VideoReviewTest, SortOrders) {
  EXPECT_EQ(Sorted("file"), (std::vector<int>{0, 1, 2, 3, 4}));
  EXPECT_EQ(Sorted("failures"), (std::vector<int>{2, 0, 3, 1, 4}));
  EXPECT_EQ(Sorted("uncertainty"), (std::vector<int>{1, 2, 4, 0, 3}));
  EXPECT_EQ(Sorted("u_model"), (std::vector<int>{1, 2, 4, 0, 3}));
  EXPECT_EQ(Sorted("u_aleatoric"), (std::vector<int>{4, 0, 2, 3, 1}));
  EXPECT_EQ(Sorted("u_reward"), (std::vector<int>{1, 4, 3, 0, 2}));
  EXPECT_EQ(Sorted("last-eval"), (std::vector<int>{3, 4, 1, 0, 2}));
  EXPECT_THROW(ParseSortKey("return"), std::invalid_argument);
}

TEST_F(VideoReviewTest, FiltersAndLimit) {
  const std::vector<VideoIndexRow> rows = LoadVideoIndex(run_->dir()).rows;
  Selection eval;
  AddFilter("kind=eval", &eval);
  EXPECT_EQ(Order(SelectRows(rows, eval)), (std::vector<int>{1, 3, 4}));
  Selection train;
  AddFilter("kind=train", &train);
  train.sort = SortKey::kFailures;
  EXPECT_EQ(Order(SelectRows(rows, train)), (std::vector<int>{2, 0}));
  Selection failed_evals;
  AddFilter("kind=eval", &failed_evals);
  AddFilter("success=0", &failed_evals);
  EXPECT_EQ(Order(SelectRows(rows, failed_evals)), (std::vector<int>{3}));
  Selection limited;
  limited.sort = SortKey::kFailures;
  limited.limit = 2;
  EXPECT_EQ(Order(SelectRows(rows, limited)), (std::vector<int>{2, 0}));
  Selection bad;
  EXPECT_THROW(AddFilter("kind=test", &bad), std::invalid_argument);
  EXPECT_THROW(AddFilter("env=1", &bad), std::invalid_argument);
}

TEST_F(VideoReviewTest, TableHasOneLinePerRowInTheChosenOrder) {
  Selection s;
  s.sort = SortKey::kFailures;
  const std::vector<VideoIndexRow> rows = SelectRows(LoadVideoIndex(run_->dir()).rows, s);
  std::istringstream table(FormatTable(rows));
  std::vector<std::string> lines;
  for (std::string line; std::getline(table, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 1 + rows.size());
  EXPECT_EQ(lines[0].rfind("#", 0), 0u);
  const std::vector<VideoIndexRow> all = RunRows();
  const std::vector<int> want = {2, 0, 3, 1, 4};
  for (size_t i = 0; i < want.size(); ++i) {
    std::istringstream fields(lines[i + 1]);
    std::string position, file, kind, episode;
    fields >> position >> file >> kind >> episode;
    EXPECT_EQ(position, std::to_string(i + 1));
    EXPECT_EQ(file, all[static_cast<size_t>(want[i])].file);
    EXPECT_EQ(kind, all[static_cast<size_t>(want[i])].id.evaluation == 0 ? "train" : "eval");
  }
  EXPECT_NE(lines[1].find("-50.00"), std::string::npos) << lines[1];
}

// Malformed copies of the index, each in a run folder of its own that shares the videos.
class MalformedIndexTest : public VideoReviewTest {
 protected:
  void SetUp() override {
    std::ifstream in(run_->index());
    for (std::string line; std::getline(in, line);) lines_.push_back(line);
    ASSERT_EQ(lines_.size(), 6u);
    dir_ = run_->dir() / "malformed";
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    for (const auto& entry : fs::directory_iterator(run_->videos())) {
      if (entry.path().extension() == ".mp4") {
        fs::create_symlink(entry.path(), dir_ / entry.path().filename());
      }
    }
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Replaces field `column` (0-based) of line `line` (1-based) and loads the index.
  std::string ErrorWith(size_t line, size_t column, const std::string& value) {
    std::vector<std::string> lines = lines_;
    std::vector<std::string> fields;
    std::stringstream split(lines[line - 1]);
    for (std::string f; std::getline(split, f, ',');) fields.push_back(f);
    fields.at(column) = value;
    std::string joined;
    for (size_t i = 0; i < fields.size(); ++i) joined += (i == 0 ? "" : ",") + fields[i];
    lines[line - 1] = joined;
    return ErrorOf(lines);
  }

  std::string ErrorOf(const std::vector<std::string>& lines, bool final_newline = true) {
    std::ofstream out(dir_ / "index.csv", std::ios::trunc);
    for (size_t i = 0; i < lines.size(); ++i) {
      out << lines[i] << (i + 1 < lines.size() || final_newline ? "\n" : "");
    }
    out.close();
    try {
      LoadVideoIndex(dir_);
    } catch (const IndexError& e) {
      return e.what();
    }
    return "";
  }

  std::vector<std::string> lines_;
  fs::path dir_;
};

::testing::AssertionResult Says(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << text << "' does not say '" << part << "'";
}

TEST_F(MalformedIndexTest, EachBadRowOrColumnIsNamed) {
  // Columns: file,kind,episode,evaluation,eval_episode,env,success,return,frames,mean_u_model,
  // mean_u_aleatoric,mean_u_reward,bayes_share
  EXPECT_TRUE(Says(ErrorWith(3, 7, "abc"), "line 3, column return: 'abc' is not a finite"));
  EXPECT_TRUE(Says(ErrorWith(4, 9, "nan"), "line 4, column mean_u_model"));
  EXPECT_TRUE(Says(ErrorWith(2, 6, "2"), "line 2, column success: 2 is out of range"));
  EXPECT_TRUE(Says(ErrorWith(2, 1, "eval"), "line 2, column kind: eval does not match"));
  EXPECT_TRUE(Says(ErrorWith(2, 1, "test"), "line 2, column kind: 'test'"));
  EXPECT_TRUE(Says(ErrorWith(5, 8, "0"), "line 5, column frames"));
  EXPECT_TRUE(Says(ErrorWith(5, 3, "-1"), "line 5, column evaluation"));
  EXPECT_TRUE(Says(ErrorWith(6, 2, ""), "line 6, column episode: '' is not an integer"));
  EXPECT_TRUE(Says(ErrorWith(3, 0, "gone.mp4"), "line 3, column file: "));
  EXPECT_TRUE(Says(ErrorWith(3, 0, "gone.mp4"), "gone.mp4 does not exist"));
  EXPECT_TRUE(Says(ErrorWith(3, 0, "../index.csv"), "line 3, column file"));
  EXPECT_TRUE(Says(ErrorWith(3, 0, lines_[1].substr(0, lines_[1].find(','))),
                   "line 3, column file: train_ep000000_env0.mp4 is indexed twice"));

  std::vector<std::string> short_row = lines_;
  short_row[3] = short_row[3].substr(0, short_row[3].rfind(','));
  EXPECT_TRUE(Says(ErrorOf(short_row), "line 4: 12 fields, the header has 13"));
  std::vector<std::string> no_column = lines_;
  no_column[0] = no_column[0].substr(0, no_column[0].rfind(','));
  EXPECT_TRUE(Says(ErrorOf(no_column), "line 1: the header has no column bayes_share"));
  EXPECT_TRUE(Says(ErrorOf({}), "empty"));
  // The untouched copy loads.
  EXPECT_EQ(ErrorOf(lines_), "");
}

TEST_F(MalformedIndexTest, AnUnfinishedLastLineIsSkippedWithAWarning) {
  std::vector<std::string> torn = lines_;
  torn.back() = torn.back().substr(0, 20);
  EXPECT_EQ(ErrorOf(torn, false), "");
  const VideoIndexTable table = LoadVideoIndex(dir_);
  EXPECT_EQ(table.rows.size(), 4u);
  ASSERT_EQ(table.warnings.size(), 1u);
  EXPECT_TRUE(Says(table.warnings[0], "line 6: no newline"));
}

TEST(VideoIndexMissingTest, ARunWithoutVideosIsNamed) {
  const fs::path dir = fs::temp_directory_path() / ("bdrl_no_videos_" + std::to_string(getpid()));
  fs::create_directories(dir);
  try {
    LoadVideoIndex(dir);
    ADD_FAILURE() << "no error";
  } catch (const IndexError& e) {
    EXPECT_TRUE(Says(std::string(e.what()), "no videos/index.csv in " + dir.string()));
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace bdrl::review
