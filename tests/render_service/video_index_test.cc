// Video names and videos/index.csv: every recorded episode of a realistic run gets its own
// name, an existing file is never chosen again, and the index holds one whole row per video,
// with no duplicates after a restart and no torn row after a crash.
#include "render_service/video_index.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace bdrl::sim {
namespace {

namespace fs = std::filesystem;

// The identities a run records, following Trainer's schedule: training batches of `envs`
// episodes recorded every `record_every` batches, an evaluation of `eval_episodes` after every
// `eval_every` training episodes but the last, and the final evaluation after the last batch.
std::vector<VideoIdentity> RunIdentities(int envs, int episodes, int record_every, int eval_every,
                                         int eval_episodes) {
  std::vector<VideoIdentity> ids;
  int evaluations = 0;
  const auto evaluate = [&](int64_t done) {
    ++evaluations;
    for (int first = 0; first < eval_episodes; first += envs) {
      for (int i = 0; i < envs; ++i) ids.push_back({evaluations, first + i, done, i});
    }
  };
  for (int64_t done = 0; done < episodes; done += envs) {
    if ((done / envs) % record_every == 0) {
      for (int i = 0; i < envs; ++i) ids.push_back({0, 0, done, i});
    }
    if ((done + envs) % eval_every == 0 && done + envs < episodes) evaluate(done + envs);
  }
  evaluate(episodes);  // the final one
  return ids;
}

TEST(VideoFileNameTest, NamesSayTheKind) {
  EXPECT_EQ(VideoFileName({0, 0, 100, 0}), "train_ep000100_env0.mp4");
  EXPECT_EQ(VideoFileName({3, 4, 200, 1}), "eval003_after000200_ep04_env1.mp4");
  EXPECT_EQ(VideoFileName({12, 123, 1234567, 10}), "eval012_after1234567_ep123_env10.mp4");
}

TEST(VideoFileNameTest, EveryRecordedEpisodeOfARunHasItsOwnFile) {
  // Evaluations 1-2 after episodes 100 and 200 (the final one), and a third after the same
  // training count as the second, as an evaluation of the finished run (--resume --eval) adds.
  std::vector<VideoIdentity> ids = RunIdentities(2, 200, 5, 100, 10);
  for (int i = 0; i < 10; ++i) ids.push_back({3, i, 200, i % 2});
  // 20 recorded training batches of 2, 3 evaluations of 10.
  ASSERT_EQ(ids.size(), 2u * 20 + 3 * 10);
  std::map<std::string, VideoIdentity> owner;
  for (const VideoIdentity& id : ids) {
    const auto [it, fresh] = owner.emplace(VideoFileName(id), id);
    EXPECT_TRUE(fresh) << it->first << " names two episodes: evaluation " << id.evaluation << " ep "
                       << id.eval_episode << " after " << id.episode << " env " << id.env_id
                       << " and evaluation " << it->second.evaluation << " ep "
                       << it->second.eval_episode << " env " << it->second.env_id;
  }
}

class VideoIndexTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* tmp = std::getenv("TEST_TMPDIR");
    dir_ = fs::path(tmp != nullptr ? tmp : fs::temp_directory_path().string()) /
           ("bdrl_video_index_test_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::vector<std::string> Lines() const {
    std::ifstream in(dir_ / "index.csv");
    std::vector<std::string> lines;
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    return lines;
  }
  static std::string Slurp(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

  fs::path dir_;
};

TEST_F(VideoIndexTest, AnExistingFileIsNeverChosenAgain) {
  const fs::path wanted = dir_ / VideoFileName({1, 0, 100, 0});
  EXPECT_EQ(FreeVideoPath(wanted, {}), wanted);
  std::ofstream(wanted) << "another episode";
  const fs::path second = FreeVideoPath(wanted, {});
  EXPECT_EQ(second.filename(), "eval001_after000100_ep00_env0_2.mp4");
  // A name the index holds is taken even when its file was deleted.
  EXPECT_EQ(FreeVideoPath(wanted, {"eval001_after000100_ep00_env0_2.mp4"}).filename(),
            "eval001_after000100_ep00_env0_3.mp4");
  EXPECT_EQ(Slurp(wanted), "another episode");
}

TEST_F(VideoIndexTest, OneWholeRowPerVideoAndNoDuplicatesAfterARestart) {
  RecordedEpisode e;
  e.evaluation = 2;
  e.eval_episode = 3;
  e.episode = 200;
  e.env_id = 1;
  for (int t = 0; t <= 4; ++t) {
    EpisodeFrame f;
    f.step = t;
    if (t > 0) f.uncertainty = {0.1 * t, 0.2, 0.4};
    f.source = t >= 3 ? 1 : 0;  // steps 3 and 4 Bayesian
    e.frames.push_back(f);
  }
  const VideoIndexRow row = MakeIndexRow("a.mp4", e, 5, true, -3.0);
  EXPECT_DOUBLE_EQ(row.mean_u_model, 0.25);
  EXPECT_DOUBLE_EQ(row.mean_u_reward, 0.4);
  EXPECT_DOUBLE_EQ(row.bayes_share, 0.5);
  {
    VideoIndex index(dir_ / "index.csv");
    EXPECT_TRUE(index.Append(row));
    EXPECT_FALSE(index.Append(row));
    e.evaluation = 0;
    EXPECT_TRUE(index.Append(MakeIndexRow("b.mp4", e, 5, false, -4.0)));
  }
  EXPECT_EQ(Lines(), (std::vector<std::string>{kVideoIndexHeader,
                                               "a.mp4,eval,200,2,3,1,1,-3,5,0.25,0.2,0.4,0.5",
                                               "b.mp4,train,200,0,3,1,0,-4,5,0.25,0.2,0.4,0.5"}));
  // A restarted renderer knows what is indexed; a torn row from a crash is cut off.
  std::ofstream(dir_ / "index.csv", std::ios::app) << "c.mp4,eval,20";
  VideoIndex again(dir_ / "index.csv");
  EXPECT_EQ(again.files(), (std::set<std::string>{"a.mp4", "b.mp4"}));
  EXPECT_FALSE(again.Append(row));
  EXPECT_TRUE(again.Append(MakeIndexRow("c.mp4", e, 5, false, -4.0)));
  const std::vector<std::string> lines = Lines();
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[3].rfind("c.mp4,train,200,", 0), 0u) << lines[3];
}

}  // namespace
}  // namespace bdrl::sim
