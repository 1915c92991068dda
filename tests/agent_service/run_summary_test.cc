#include "agent_service/run_summary.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace bdrl::agent {
namespace {

TEST(RunSummary, WrittenFileParsesBackWithEveryField) {
  RunSummary s;
  s.run_name = "FetchPush__sac_bayes__7__20240102-030405";
  s.task = "FetchPush";
  s.algorithm = "sac";
  s.bayes = true;
  s.seed = 7;
  s.config_fnv1a64 = "0123456789abcdef";
  s.git_revision = "unknown";
  s.episodes = 150;
  s.env_steps = 7500;
  s.grasped_episodes = 30;
  s.discarded_episodes = 4;
  // 120 standard-start episodes: returns -i, the last 100 half successes.
  std::vector<double> returns;
  std::vector<char> successes;
  for (int i = 0; i < 120; ++i) {
    returns.push_back(-i);
    successes.push_back(i % 2 == 0 ? 1 : 0);
  }
  SummarizeReturns(returns, successes, &s);
  s.eval_episodes = 10;
  s.eval_success = 0.3;
  s.eval_return = -31.25;
  s.wall_s = 12.5;
  s.env_steps_per_s = 600.0;
  const std::string path = ::testing::TempDir() + "/run_summary_test.json";
  WriteRunSummary(path, s);

  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("run_name"), s.run_name);
  EXPECT_EQ(j.at("task"), "FetchPush");
  EXPECT_EQ(j.at("algorithm"), "sac");
  EXPECT_EQ(j.at("bayes"), true);
  EXPECT_EQ(j.at("seed"), 7);
  EXPECT_EQ(j.at("config_fnv1a64"), "0123456789abcdef");
  EXPECT_EQ(j.at("git_revision"), "unknown");
  EXPECT_EQ(j.at("episodes"), 150);
  EXPECT_EQ(j.at("env_steps"), 7500);
  EXPECT_EQ(j.at("grasped_episodes"), 30);
  EXPECT_EQ(j.at("discarded_episodes"), 4);
  EXPECT_DOUBLE_EQ(j.at("mean_return_all").get<double>(), -59.5);      // mean of 0..119
  EXPECT_DOUBLE_EQ(j.at("mean_return_last100").get<double>(), -69.5);  // mean of 20..119
  EXPECT_DOUBLE_EQ(j.at("success_last100").get<double>(), 0.5);
  EXPECT_EQ(j.at("eval_episodes"), 10);
  EXPECT_DOUBLE_EQ(j.at("eval_success").get<double>(), 0.3);
  EXPECT_DOUBLE_EQ(j.at("eval_return").get<double>(), -31.25);
  EXPECT_DOUBLE_EQ(j.at("wall_s").get<double>(), 12.5);
  EXPECT_DOUBLE_EQ(j.at("env_steps_per_s").get<double>(), 600.0);
  EXPECT_EQ(j.size(), 19u);
  std::remove(path.c_str());
}

TEST(RunSummary, NoEpisodesGivesZeros) {
  RunSummary s;
  s.mean_return_all = 5;
  SummarizeReturns({}, {}, &s);
  EXPECT_EQ(s.mean_return_all, 0.0);
  EXPECT_EQ(s.mean_return_last100, 0.0);
  EXPECT_EQ(s.success_last100, 0.0);
}

TEST(RunSummary, UnwritablePathThrows) {
  EXPECT_THROW(WriteRunSummary("/nonexistent-dir/summary.json", RunSummary{}), std::runtime_error);
}

}  // namespace
}  // namespace bdrl::agent
