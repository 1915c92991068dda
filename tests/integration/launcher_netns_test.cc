// bdrl-launch end to end in a private network namespace: a tiny Bayes-on FetchReach run leaves
// a complete run folder; a service killed mid-run is restarted (a new heartbeat pid and a
// launch.log line), and a restarted bdrl-uncertainty goes on from its checkpoint, replay
// included; summary.json names the run (task, algorithm, Bayes, seed, config hash, revision) and
// config.yaml holds bdrl-uncertainty's section; SIGTERM to the launcher stops every child, and
// the checkpoint the agent writes then loads (an evaluation resumed from it).
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "bdrl/evaluation_result_t.hpp"
#include "bdrl/heartbeat_t.hpp"
#include "common/clock.h"
#include "common/lcm_bus.h"
#include "common/run_identity.h"
#include "support/child_process.h"

namespace bdrl {
namespace {

const std::string kLaunch = BDRL_BINARY_DIR "/launcher/bdrl-launch";
const std::string kConfig = BDRL_SOURCE_DIR "/configs/sac_her_reach.yaml";

class LauncherNetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    BDRL_SKIP_WITHOUT_NETNS();
    runs_ = ::testing::TempDir() + "/launcher_netns_runs";
    std::filesystem::remove_all(runs_);
    bus_ = std::make_unique<LcmBus>();
    bus_->Subscribe<heartbeat_t>(
        "HEARTBEAT",
        [this](const std::string&, const heartbeat_t& b) {
          if (b.run_id == run_) pids_[b.service].insert(b.pid);
          for (int i = 0; i < b.num_counters; ++i) {
            const auto c = static_cast<size_t>(i);
            counters_[b.run_id + " " + b.service][b.counter_names[c]] = b.counter_values[c];
          }
        },
        nullptr, 200);
  }

  std::unique_ptr<testing::ChildProcess> Launch(const std::string& run, int episodes,
                                                int seed = 1) {
    run_ = run;
    return std::make_unique<testing::ChildProcess>(
        std::vector<std::string>{kLaunch,           "--no-dashboard",
                                 "--seed",          std::to_string(seed),
                                 "--run-name",      run,
                                 "--restart-delay", "0.2",
                                 "--progress",      "5",
                                 "--config",        kConfig,
                                 "--bayes",         "on",
                                 "--episodes",      std::to_string(episodes),
                                 "--set",           "runs_dir=" + runs_,
                                 "--set",           "eval_episodes=2",
                                 "--set",           "eval_every=0",
                                 "--set",           "record_every=0",
                                 "--set",           "checkpoint_every=8"});
  }

  // Handles traffic until `done` or the timeout; false on timeout.
  template <typename Done>
  bool HandleUntil(Done done, double timeout_s) {
    const double deadline = MonotonicSeconds() + timeout_s;
    while (!done()) {
      if (MonotonicSeconds() > deadline) return false;
      bus_->Handle(50);
    }
    return true;
  }

  std::string Read(const std::string& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

  std::string runs_, run_;
  std::unique_ptr<LcmBus> bus_;
  std::map<std::string, std::set<int>> pids_;
  // "<run> <service>" -> the newest heartbeat's counters
  std::map<std::string, std::map<std::string, int64_t>> counters_;
};

TEST_F(LauncherNetnsTest, TinyRunRestartsAKilledServiceAndLeavesACompleteFolder) {
  auto launcher = Launch("tiny", 24);
  ASSERT_TRUE(HandleUntil([&] { return !pids_["bdrl-agent"].empty(); }, 120.0))
      << "the agent never started (no heartbeat)";
  ASSERT_TRUE(HandleUntil([&] { return !pids_["bdrl-render"].empty(); }, 60.0))
      << "no heartbeat from bdrl-render";
  ASSERT_EQ(pids_["bdrl-render"].size(), 1u);
  const int render = *pids_["bdrl-render"].begin();
  ASSERT_EQ(kill(render, SIGKILL), 0);
  EXPECT_TRUE(HandleUntil([&] { return pids_["bdrl-render"].size() >= 2; }, 60.0))
      << "bdrl-render was not restarted";
  // bdrl-uncertainty after its first checkpoint (8 episodes): the new one loads it.
  const std::string dir = runs_ + "/tiny";
  ASSERT_TRUE(HandleUntil([&] { return std::filesystem::exists(dir + "/bayes.bnn"); }, 120.0))
      << "bdrl-uncertainty wrote no checkpoint";
  ASSERT_TRUE(HandleUntil([&] { return !pids_["bdrl-uncertainty"].empty(); }, 60.0))
      << "no heartbeat from bdrl-uncertainty";
  ASSERT_EQ(pids_["bdrl-uncertainty"].size(), 1u);
  ASSERT_EQ(kill(*pids_["bdrl-uncertainty"].begin(), SIGKILL), 0);
  EXPECT_TRUE(HandleUntil([&] { return pids_["bdrl-uncertainty"].size() >= 2; }, 60.0))
      << "bdrl-uncertainty was not restarted";
  ASSERT_TRUE(HandleUntil([&] { return !launcher->running(); }, 240.0)) << "run did not end";
  const int status = launcher->Stop();
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  for (const char* f : {"config.yaml", "checkpoint.bnn", "summary.json", "log.lcmlog.00",
                        "episodes.csv", "logs/launch.log", "logs/bdrl-agent.log"}) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
  }
  EXPECT_NE(Read(dir + "/logs/launch.log").find("restarted bdrl-render"), std::string::npos);
  EXPECT_NE(Read(dir + "/summary.json").find("\"episodes\": 24"), std::string::npos);
  const nlohmann::json summary = nlohmann::json::parse(Read(dir + "/summary.json"));
  EXPECT_EQ(summary.at("run_name"), "tiny");
  EXPECT_EQ(summary.at("task"), "FetchReach");
  EXPECT_EQ(summary.at("algorithm"), "sac");
  EXPECT_EQ(summary.at("bayes"), true);
  EXPECT_EQ(summary.at("seed"), 1);
  EXPECT_EQ(summary.at("git_revision"), GitRevision());
  const std::string config = Read(dir + "/config.yaml");
  EXPECT_EQ(summary.at("config_fnv1a64"), Fnv1a64Hex(config));
  // bdrl-uncertainty started from this file (the launcher passes --config, not its keys).
  EXPECT_NE(config.find("\nuncertainty.mc_samples: 20"), std::string::npos) << config;
  // --bayes on with SAC is the bonus mechanism, resolved before the file was written.
  for (const char* line : {"\nbayes_mechanism: \"bonus\"", "\nbayes_exploration: \"policy\"",
                           "\nbayes_bonus: 0.3", "\nbayes_eval: \"policy\""}) {
    EXPECT_NE(config.find(line), std::string::npos) << line << "\n" << config;
  }
  // The launcher started bdrl-render with the file's render.* keys.
  EXPECT_NE(config.find("\nrender.max_queue: 256"), std::string::npos) << config;
  EXPECT_NE(Read(dir + "/logs/bdrl-uncertainty.log").find("state_dim 13, T 20"), std::string::npos);
  // 24 training + 2 evaluation episodes, one CSV row each, below the header.
  const std::string csv = Read(dir + "/episodes.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 27);
  EXPECT_EQ(pids_["bdrl-uncertainty"].size(), 2u);
  EXPECT_NE(Read(dir + "/logs/launch.log").find("restarted bdrl-uncertainty"), std::string::npos);
  // "loaded <dir>/bayes.bnn (E episodes, R in the replay, ...)" with R = E >= 8.
  const std::string log = Read(dir + "/logs/bdrl-uncertainty.log");
  const size_t at = log.find("loaded " + dir + "/bayes.bnn (");
  ASSERT_NE(at, std::string::npos) << log;
  std::istringstream line(log.substr(log.find('(', at) + 1));
  long episodes = 0, replay = 0;
  std::string word;
  line >> episodes >> word >> replay;
  EXPECT_GE(episodes, 8);
  EXPECT_EQ(replay, episodes);
  for (const auto& [service, pids] : pids_) {
    for (int pid : pids) EXPECT_NE(kill(pid, 0), 0) << service << " pid " << pid << " left";
  }
}

// Two whole runs at once on one LCM URL (seeds 1 and 2, Bayes on): each sim and each renderer
// serves only its own run and counts the other's traffic (bad_tag: the runs have different
// keys); both runs complete with exactly their own episodes.
TEST_F(LauncherNetnsTest, TwoRunsOnOneUrlDoNotMix) {
  auto a = Launch("mix_a", 12, 1);
  auto b = Launch("mix_b", 12, 2);
  ASSERT_TRUE(HandleUntil([&] { return !a->running() && !b->running(); }, 400.0))
      << "the runs did not end";
  for (auto* launcher : {a.get(), b.get()}) {
    const int status = launcher->Stop();
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0);
  }
  for (const std::string run : {"mix_a", "mix_b"}) {
    const std::string csv = Read(runs_ + "/" + run + "/episodes.csv");
    EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 12 + 2) << run;
    std::istringstream lines(csv);
    std::string line;
    std::getline(lines, line);  // header
    while (std::getline(lines, line)) EXPECT_NE(line.find("," + run + ","), std::string::npos);
    const nlohmann::json summary = nlohmann::json::parse(Read(runs_ + "/" + run + "/summary.json"));
    EXPECT_EQ(summary.at("episodes"), 12) << run;
    // Each sim saw the other run's batches and answered none of them: each run has its own key,
    // so they fail the tag before the run-id check could count them as foreign_run.
    EXPECT_GT(counters_[run + " bdrl-sim"]["bad_tag"], 0) << run;
    EXPECT_EQ(counters_[run + " bdrl-sim"]["foreign_run"], 0) << run;
  }
}

TEST_F(LauncherNetnsTest, SigtermStopsEveryChild) {
  auto launcher = Launch("stopped", 100000);
  const auto all_beat = [&] {
    for (const char* s :
         {"bdrl-agent", "bdrl-logger", "bdrl-sim", "bdrl-uncertainty", "bdrl-render"}) {
      if (pids_[s].empty()) return false;
    }
    return true;
  };
  ASSERT_TRUE(HandleUntil(all_beat, 120.0)) << "not every service sent a heartbeat";
  // A few training episodes, so that the checkpoint the agent writes on SIGTERM holds them.
  auto& agent = counters_["stopped bdrl-agent"];
  ASSERT_TRUE(HandleUntil([&] { return agent["episodes"] >= 3; }, 120.0));
  const int64_t trained = agent["episodes"];
  const int status = launcher->Stop(SIGTERM, 120.0);
  ASSERT_TRUE(WIFEXITED(status)) << "launcher did not exit on SIGTERM";
  EXPECT_EQ(WEXITSTATUS(status), 128 + SIGTERM);
  for (const auto& [service, pids] : pids_) {
    for (int pid : pids) EXPECT_NE(kill(pid, 0), 0) << service << " pid " << pid << " left";
  }
  EXPECT_TRUE(std::filesystem::exists(runs_ + "/stopped/config.yaml"));
  EXPECT_FALSE(std::filesystem::exists(runs_ + "/stopped/summary.json"));
  // The checkpoint written on the way out loads: the run evaluated from it starts from at least
  // the training episodes done when the signal came (the periodic one, every 8, may hold fewer).
  ASSERT_TRUE(std::filesystem::exists(runs_ + "/stopped/checkpoint.bnn"));
  std::vector<evaluation_result_t> evals;
  bus_->Subscribe<evaluation_result_t>(
      "AGENT_EVAL",
      [&](const std::string&, const evaluation_result_t& r) {
        if (r.run_id.rfind("stopped", 0) == 0) evals.push_back(r);
      },
      nullptr, 100);
  testing::ChildProcess eval(
      {kLaunch, "--no-dashboard", "--no-render", "--resume", runs_ + "/stopped", "--eval", "2"});
  ASSERT_TRUE(HandleUntil([&] { return !eval.running(); }, 300.0)) << "the evaluation hung";
  const int eval_status = eval.Stop();
  ASSERT_TRUE(WIFEXITED(eval_status));
  EXPECT_EQ(WEXITSTATUS(eval_status), 0);
  ASSERT_EQ(evals.size(), 1u);
  EXPECT_EQ(evals[0].num_episodes, 2);
  EXPECT_GE(evals[0].episode, trained);
}

}  // namespace
}  // namespace bdrl
