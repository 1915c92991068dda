// A whole run under bdrl-launch, watched from a multi-process test: the launcher as a child
// process, an LCM bus that follows the run's heartbeats (every pid of each service, the newest
// beat of each) and its training episodes, event-driven waits with timeouts, and the check that
// every episode of the run is in episodes.csv exactly once.
#pragma once

#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "bdrl/episode_summary_t.hpp"
#include "bdrl/heartbeat_t.hpp"
#include "common/clock.h"
#include "common/lcm_bus.h"
#include "logger/csv_writer.h"
#include "support/child_process.h"
#include "support/handle_until.h"
#include "support/heartbeat_counter.h"
#include "support/read_file.h"

namespace bdrl::testing {

// In run folder `dir`: training episodes 0..episodes-1 once each in episodes.csv, eval_episodes
// evaluation rows, every row a whole episode of `steps`, and the launcher's records check passed
// over `records` records.
inline void ExpectEveryEpisodeOnce(const std::string& dir, int episodes, int eval_episodes,
                                   int steps, int64_t records) {
  const std::string log = ReadFile(dir + "/logs/launch.log");
  EXPECT_NE(log.find("complete (summary.json written; " + std::to_string(records) +
                     " records, each once in the CSVs and the event log"),
            std::string::npos)
      << log;
  const std::vector<logger::CsvRow> rows = logger::ParseCsv(ReadFile(dir + "/episodes.csv"));
  ASSERT_FALSE(rows.empty());
  const auto& header = rows.front();
  const auto col = [&](const std::string& name) {
    return static_cast<size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const size_t episode = col("episode"), evaluation = col("evaluation"), length = col("length");
  ASSERT_LT(episode, header.size());
  ASSERT_LT(evaluation, header.size());
  ASSERT_LT(length, header.size());
  std::map<int64_t, int> training;
  int evaluations = 0;
  for (size_t i = 1; i < rows.size(); ++i) {
    if (rows[i].at(evaluation) == "1") {
      ++evaluations;
    } else {
      ++training[std::stoll(rows[i].at(episode))];
    }
    EXPECT_EQ(rows[i].at(length), std::to_string(steps));
  }
  EXPECT_EQ(training.size(), static_cast<size_t>(episodes));
  for (int64_t k = 0; k < episodes; ++k) EXPECT_EQ(training[k], 1) << "episode " << k;
  EXPECT_EQ(evaluations, eval_episodes);
}

// bdrl-launch's arguments for a short run of a multi-process test: no dashboard, a progress
// line every 5 s, a small update budget (batch 64); `extra` follows.
inline std::vector<std::string> ShortRunArgs(const std::string& config, int episodes,
                                             int eval_every, int eval_episodes,
                                             int checkpoint_every,
                                             const std::string& updates_per_step,
                                             const std::vector<std::string>& extra) {
  std::vector<std::string> args{"--no-dashboard",
                                "--progress",
                                "5",
                                "--config",
                                config,
                                "--episodes",
                                std::to_string(episodes),
                                "--set",
                                "eval_every=" + std::to_string(eval_every),
                                "--set",
                                "eval_episodes=" + std::to_string(eval_episodes),
                                "--set",
                                "checkpoint_every=" + std::to_string(checkpoint_every),
                                "--set",
                                "updates_per_step=" + updates_per_step,
                                "--set",
                                "batch_size=64"};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

class LaunchedRun {
 public:
  // runs_dir: where the run folder goes (emptied first unless keep: a resume); run: its name.
  LaunchedRun(std::string runs_dir, std::string run, bool keep = false)
      : runs_(std::move(runs_dir)), run_(std::move(run)) {
    if (!keep) std::filesystem::remove_all(runs_ + "/" + run_);
    bus_ = std::make_unique<LcmBus>();
    bus_->Subscribe<heartbeat_t>(
        "HEARTBEAT",
        [this](const std::string&, const heartbeat_t& b) {
          if (b.run_id != run_) return;
          std::vector<int>& pids = pids_[b.service];
          if (std::find(pids.begin(), pids.end(), b.pid) == pids.end()) pids.push_back(b.pid);
          beats_[b.service] = b;
          pid_beats_[{b.service, b.pid}] = b;
        },
        nullptr, 200);
    bus_->Subscribe<episode_summary_t>(
        "AGENT_EPISODE",
        [this](const std::string&, const episode_summary_t& s) {
          if (s.run_id == run_ && !s.evaluation) episode_ = std::max(episode_, s.episode);
        },
        nullptr, 1000);
  }

  // Starts bdrl-launch with args after the binary; the run name and runs_dir are added unless
  // args resume a run (--resume DIR names both).
  void Start(const std::string& launch, std::vector<std::string> args) {
    std::vector<std::string> argv{launch};
    if (std::find(args.begin(), args.end(), "--resume") == args.end()) {
      argv.insert(argv.end(), {"--run-name", run_, "--set", "runs_dir=" + runs_});
    }
    argv.insert(argv.end(), args.begin(), args.end());
    launcher_ = std::make_unique<ChildProcess>(argv);
  }

  template <typename Done>
  bool HandleUntil(Done done, double timeout_s) {
    return testing::HandleUntil(*bus_, done, timeout_s);
  }
  bool WaitForEpisode(int64_t episode, double timeout_s = 300.0) {
    return HandleUntil([&] { return episode_ >= episode; }, timeout_s);
  }
  // The newest pid of a service that has beaten; -1 when none has.
  int Pid(const std::string& service) const {
    const auto it = pids_.find(service);
    return it == pids_.end() || it->second.empty() ? -1 : it->second.back();
  }
  // Every pid of a service that has beaten, in the order they were first heard.
  std::vector<int> Pids(const std::string& service) const {
    const auto it = pids_.find(service);
    return it == pids_.end() ? std::vector<int>{} : it->second;
  }
  // A counter on the newest beat heard from one process of a service.
  int64_t Counter(const std::string& service, int pid, const std::string& name) {
    return HeartbeatCounter(pid_beats_[{service, pid}], name);
  }
  size_t PidCount(const std::string& service) const {
    const auto it = pids_.find(service);
    return it == pids_.end() ? 0 : it->second.size();
  }
  const heartbeat_t& Beat(const std::string& service) { return beats_[service]; }
  int64_t Counter(const std::string& service, const std::string& name) {
    return HeartbeatCounter(beats_[service], name);
  }
  // The launcher's exit code (128 + signal when killed); -1 when it did not end in time.
  int WaitForExit(double timeout_s = 300.0) {
    return HandleUntilExit(*bus_, *launcher_, timeout_s);
  }

  std::string Dir() const { return runs_ + "/" + run_; }
  // For a test's own subscriptions beside the run's heartbeats and episodes.
  LcmBus& bus() { return *bus_; }
  std::string LaunchLog() const { return ReadFile(Dir() + "/logs/launch.log"); }

  // ExpectEveryEpisodeOnce (below) on this run's folder.
  void ExpectEveryEpisodeOnce(int episodes, int eval_episodes, int steps, int64_t records) {
    testing::ExpectEveryEpisodeOnce(Dir(), episodes, eval_episodes, steps, records);
  }

 private:
  std::string runs_, run_;
  std::unique_ptr<LcmBus> bus_;
  std::unique_ptr<ChildProcess> launcher_;
  std::map<std::string, std::vector<int>> pids_;                  // in the order first heard
  std::map<std::string, heartbeat_t> beats_;                      // the newest per service
  std::map<std::pair<std::string, int>, heartbeat_t> pid_beats_;  // the newest per process
  int64_t episode_ = -1;
};

}  // namespace bdrl::testing
