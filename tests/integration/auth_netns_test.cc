// Forged messages against a real run under bdrl-launch, from a separate LCM publisher in the
// same network namespace: a sim RESET of the run with seq INT64_MAX (alone and in a batch) and
// heartbeats with a child's pid. With message tags on (the default) every forged message is
// dropped for its tag and counted (the sim's bad_tag, the launcher's count), a SIGSTOPped
// bdrl-render is still found hung although forged beats carry its pid, and every message in the
// run's LCM log verifies with the run's key, decodes, and replays in bdrl-dashboard. With --no-auth
// the sim's seq window drops the RESET (seq_jump) and the launcher's checks reject a forged beat
// with a guessed seq. Both runs complete.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>

#include <algorithm>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <regex>
#include <set>

#include "bdrl/heartbeat_t.hpp"
#include "bdrl/sim_batch_command_t.hpp"
#include "bdrl/sim_command_t.hpp"
#include "common/clock.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "common/lcm_log.h"
#include "common/message_tag.h"
#include "launcher/supervisor.h"
#include "sim_service/sim_protocol.h"
#include "support/child_process.h"
#include "support/handle_until.h"
#include "support/read_file.h"

namespace bdrl {
namespace {

using bdrl::testing::ReadFile;

const std::string kLaunch = BDRL_BINARY_DIR "/launcher/bdrl-launch";
const std::string kConfig = BDRL_SOURCE_DIR "/configs/sac_her_reach.yaml";
const std::string kDashboard = BDRL_BINARY_DIR "/logger/bdrl-dashboard";

// The number in the launcher's last "dropped N message(s) ...; rejected M heartbeat(s)" line.
int64_t LaunchLogCount(const std::string& log, const std::string& pattern) {
  const std::regex re(pattern);
  int64_t value = -1;
  for (auto it = std::sregex_iterator(log.begin(), log.end(), re); it != std::sregex_iterator();
       ++it) {
    value = std::stoll((*it)[1].str());
  }
  return value;
}

class AuthNetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    BDRL_SKIP_WITHOUT_NETNS();
    runs_ = ::testing::TempDir() + "/auth_netns_runs";
    std::filesystem::remove_all(runs_);
    bus_ = std::make_unique<LcmBus>();  // no key: a host on the LAN without the run's key
    bus_->Subscribe<heartbeat_t>(
        kHeartbeatChannel,
        [this](const std::string&, const heartbeat_t& b) {
          if (b.run_id != run_) return;
          pids_[b.service].insert(b.pid);
          last_[b.service] = b;
          for (int i = 0; i < b.num_counters; ++i) {
            const auto c = static_cast<size_t>(i);
            int64_t& most = counters_[b.service][b.counter_names[c]];
            most = std::max(most, b.counter_values[c]);
          }
        },
        nullptr, 200);
    wrong_key_ = std::make_unique<LcmBus>();
    wrong_key_->UseKey(std::vector<uint8_t>(kRunKeyBytes, 0x5a));
  }

  // --hang-timeout 20: live services beat every second, so 20 s of silence is a hang even on a
  // loaded machine (4 s killed a live bdrl-logger there), and the stopped bdrl-render is caught
  // well within the 120 s the test waits.
  std::unique_ptr<testing::ChildProcess> Launch(const std::string& run, int episodes,
                                                std::vector<std::string> extra) {
    run_ = run;
    std::vector<std::string> argv{kLaunch,           "--no-dashboard",
                                  "--run-name",      run,
                                  "--restart-delay", "0.2",
                                  "--hang-timeout",  "20",
                                  "--progress",      "5",
                                  "--config",        kConfig,
                                  "--bayes",         "off",
                                  "--episodes",      std::to_string(episodes),
                                  "--set",           "runs_dir=" + runs_,
                                  "--set",           "eval_episodes=2",
                                  "--set",           "eval_every=0",
                                  "--set",           "record_every=0",
                                  "--set",           "checkpoint_every=0"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return std::make_unique<testing::ChildProcess>(argv);
  }

  template <typename Done>
  bool HandleUntil(Done done, double timeout_s) {
    const double deadline = MonotonicSeconds() + timeout_s;
    while (!done()) {
      if (MonotonicSeconds() > deadline) return false;
      bus_->Handle(50);
    }
    return true;
  }

  // The forged RESET of env 0 with seq INT64_MAX, alone and in a batch, from both buses.
  int ForgeResets() {
    sim_command_t reset{};
    reset.utime = WallMicros();
    reset.run_id = run_;
    reset.seq = std::numeric_limits<int64_t>::max();
    reset.env_id = 0;
    reset.command = sim_command_t::COMMAND_RESET;
    reset.seed = 666;
    reset.action_dim = 0;
    sim_batch_command_t batch;
    batch.utime = reset.utime;
    batch.run_id = run_;
    batch.num_commands = 1;
    batch.commands = {reset};
    for (LcmBus* bus : {bus_.get(), wrong_key_.get()}) {
      bus->Publish(sim::kSimCommandChannel, reset);
      bus->Publish(sim::kSimCommandBatchChannel, batch);
    }
    return 4;
  }

  // The newest beat of `service` with its seq and uptime moved ahead (the strongest forgery: it
  // passes every check but the tag), from both buses. Our own forgeries come back to
  // the listener with the same pid, so they never look like a new process.
  int ForgeBeats(const std::string& service, int64_t seq_ahead) {
    heartbeat_t beat = last_.at(service);
    beat.seq += seq_ahead;
    beat.uptime_s += static_cast<double>(seq_ahead);
    beat.utime = WallMicros();
    for (LcmBus* bus : {bus_.get(), wrong_key_.get()}) bus->Publish(kHeartbeatChannel, beat);
    return 2;
  }

  std::string runs_, run_;
  std::unique_ptr<LcmBus> bus_, wrong_key_;
  std::map<std::string, std::set<int>> pids_;
  std::map<std::string, heartbeat_t> last_;
  std::map<std::string, std::map<std::string, int64_t>> counters_;  // service -> most seen
};

// Long enough that the run outlives the stopped renderer's 20 s of silence and its restart on a
// fast machine too (40 episodes can take under 15 s).
constexpr int kTaggedEpisodes = 120;

TEST_F(AuthNetnsTest, TaggedRunDropsForgeriesAndAForgedBeatHidesNoHang) {
  auto launcher = Launch("auth_on", kTaggedEpisodes, {});
  ASSERT_TRUE(HandleUntil([&] { return !pids_["bdrl-agent"].empty(); }, 120.0))
      << "the agent never started (no heartbeat)";
  ASSERT_TRUE(HandleUntil([&] { return last_.count("bdrl-render") > 0; }, 10.0));
  const std::string dir = runs_ + "/auth_on";
  int forged_commands = ForgeResets();
  int forged_beats = ForgeBeats("bdrl-sim", 1000);
  // bdrl-render hangs; forged beats with its pid (newest seq + 1000 and on) keep coming.
  const int render = last_.at("bdrl-render").pid;
  const heartbeat_t render_beat = last_.at("bdrl-render");
  ASSERT_EQ(kill(render, SIGSTOP), 0);
  int64_t ahead = 1000;
  double next_forgery = 0.0;
  const bool restarted = HandleUntil(
      [&] {
        if (MonotonicSeconds() >= next_forgery) {
          last_["bdrl-render"] = render_beat;
          forged_beats += ForgeBeats("bdrl-render", ahead++);
          next_forgery = MonotonicSeconds() + 0.2;
        }
        return pids_["bdrl-render"].size() >= 2;
      },
      120.0);
  EXPECT_TRUE(restarted) << "the hung bdrl-render was not restarted: a forged beat hid it";
  forged_commands += ForgeResets();
  ASSERT_TRUE(HandleUntil([&] { return !launcher->running(); }, 400.0)) << "run did not end";
  const int status = launcher->Stop();
  testing::HandleQueued(*bus_);  // the services' final beats
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);

  const std::string launch_log = ReadFile(dir + "/logs/launch.log");
  EXPECT_NE(launch_log.find("complete (summary.json written"), std::string::npos) << launch_log;
  EXPECT_NE(launch_log.find("bdrl-render sent no heartbeat"), std::string::npos) << launch_log;
  EXPECT_NE(launch_log.find("message tags on"), std::string::npos);
  // Every forged beat reached the launcher and failed its tag (nothing else fails there).
  EXPECT_GE(LaunchLogCount(launch_log, "dropped (\\d+) message\\(s\\) without a valid tag"),
            forged_beats)
      << launch_log;
  // The sim dropped the forged commands for their tags: none reached its seq check.
  EXPECT_GE(counters_["bdrl-sim"]["bad_tag"], forged_commands);
  EXPECT_EQ(counters_["bdrl-sim"]["seq_jump"], 0);
  EXPECT_EQ(counters_["bdrl-sim"]["stale_seq"], 0);
  const std::string csv = ReadFile(dir + "/episodes.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + kTaggedEpisodes + 2);

  struct stat st {};
  ASSERT_EQ(stat((dir + "/run.key").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  // The run's LCM log (as lcm-logger would record it): every message tagged with the run's
  // key, and every bdrl message valid as its type, trailer and all.
  MessageTagger tagger(ReadKeyFile(dir + "/run.key"));
  const auto entries = ReadLogWithLcm(dir + "/log.lcmlog.00");
  ASSERT_GT(entries.size(), 100u);
  for (const auto& e : entries) {
    ASSERT_EQ(tagger.Verify(e.channel, e.data.data(), e.data.size()), MessageTagger::Verdict::kOk)
        << e.channel << " event " << e.event_number;
    bool known = false;
    const LcmCheck check = ValidateAnyLcm(e.data.data(), e.data.size(), &known);
    EXPECT_TRUE(check.ok() || !known) << e.channel << ": " << check.Describe();
  }
  // bdrl-dashboard's replay of the tagged log (no key needed to read it) shows the whole run
  // and the services' bad_tag counts.
  std::string screen;
  const int dump = launcher::RunCapture({kDashboard, "--dump", "--log", dir + "/log.lcmlog.00",
                                         "--run-id", "auth_on", "--width", "120"},
                                        &screen);
  EXPECT_TRUE(WIFEXITED(dump) && WEXITSTATUS(dump) == 0) << screen;
  EXPECT_NE(screen.find("episode " + std::to_string(kTaggedEpisodes)), std::string::npos) << screen;
  EXPECT_NE(screen.find("bad_tag="), std::string::npos) << screen;
}

TEST_F(AuthNetnsTest, UntaggedRunDropsTheForgedResetBySeqAndRejectsAGuessedBeat) {
  auto launcher = Launch("auth_off", 16, {"--no-auth"});
  ASSERT_TRUE(HandleUntil([&] { return !pids_["bdrl-agent"].empty(); }, 120.0))
      << "the agent never started (no heartbeat)";
  ASSERT_TRUE(HandleUntil([&] { return last_.count("bdrl-sim") > 0; }, 10.0));
  ForgeResets();
  // A forged beat with the sim's pid and a guessed seq: behind the genuine ones.
  heartbeat_t guessed = last_.at("bdrl-sim");
  guessed.seq = 0;
  guessed.uptime_s = 0.0;
  for (int i = 0; i < 5; ++i) bus_->Publish(kHeartbeatChannel, guessed);
  EXPECT_TRUE(HandleUntil([&] { return counters_["bdrl-sim"]["seq_jump"] >= 2; }, 20.0))
      << "the forged RESETs were not counted as seq_jump";
  ASSERT_TRUE(HandleUntil([&] { return !launcher->running(); }, 300.0)) << "run did not end";
  const int status = launcher->Stop();
  testing::HandleQueued(*bus_);  // the services' final beats
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the forged RESET stopped the run";
  const std::string dir = runs_ + "/auth_off";
  const std::string launch_log = ReadFile(dir + "/logs/launch.log");
  EXPECT_NE(launch_log.find("complete (summary.json written"), std::string::npos) << launch_log;
  EXPECT_NE(launch_log.find("message tags off"), std::string::npos);
  EXPECT_GE(LaunchLogCount(launch_log, "rejected (\\d+) heartbeat\\(s\\)"), 5) << launch_log;
  EXPECT_EQ(counters_["bdrl-sim"]["stale_seq"], 0);
  EXPECT_EQ(counters_["bdrl-sim"].count("bad_tag"), 0u);
  EXPECT_FALSE(std::filesystem::exists(dir + "/run.key"));
  const std::string csv = ReadFile(dir + "/episodes.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 16 + 2);
  for (const auto& e : ReadLogWithLcm(dir + "/log.lcmlog.00")) {
    bool known = false;
    const LcmCheck check = ValidateAnyLcm(e.data.data(), e.data.size(), &known);
    EXPECT_TRUE(check.ok() || !known) << e.channel << ": " << check.Describe();
  }
}

}  // namespace
}  // namespace bdrl
