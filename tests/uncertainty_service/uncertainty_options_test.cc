// The uncertainty.* section of a run's config.yaml, the run keys bdrl-uncertainty follows, and
// bdrl-uncertainty --config.
#include "uncertainty_service/uncertainty_options.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "support/child_process.h"
#include "support/read_file.h"

namespace bdrl::uncertainty {
namespace {

using bdrl::testing::ReadFile;

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(UncertaintyOptions, DefaultsAreTheServiceDefaults) {
  RunKeys a;
  UncertaintyOptions u;
  a.task = "FetchPush";
  const UncertaintySettings r = ResolveUncertainty(a, u);
  const UncertaintyServerConfig d;
  EXPECT_EQ(r.server.network.state_dim, 28);
  EXPECT_EQ(r.server.network.hidden, d.network.hidden);
  EXPECT_EQ(r.server.network.return_hidden, d.network.return_hidden);
  EXPECT_EQ(r.server.network.dropout, d.network.dropout);
  EXPECT_EQ(r.server.network.concrete_dropout, d.network.concrete_dropout);
  EXPECT_EQ(r.server.estimator.mc_samples, d.estimator.mc_samples);
  EXPECT_EQ(r.server.warmup_episodes, d.warmup_episodes);
  EXPECT_EQ(r.server.warmup_updates, d.warmup_updates);
  EXPECT_EQ(r.server.trainer.batch_size, d.trainer.batch_size);
  EXPECT_EQ(r.lockstep_config.gap_s, LockstepConfig{}.gap_s);
  EXPECT_EQ(r.lockstep_config.wait_s, LockstepConfig{}.wait_s);
  EXPECT_EQ(r.updates_per_episode, 50.0);
  EXPECT_EQ(r.lockstep_config.updates_per_episode, 50.0);
  EXPECT_EQ(r.stats_every, 5);
  // The variants are off: the return head learns G_t, the action head the executed actions.
  EXPECT_FALSE(r.server.trainer.critic_return_target);
  EXPECT_FALSE(r.server.trainer.policy_action_target);
  EXPECT_FALSE(NeedsPolicySnapshots(u));
  EXPECT_EQ(u.snapshot_every, 50);
  u.return_target = "critic";
  u.action_target = "policy";
  const UncertaintySettings v = ResolveUncertainty(a, u);
  EXPECT_TRUE(v.server.trainer.critic_return_target);
  EXPECT_TRUE(v.server.trainer.policy_action_target);
  EXPECT_TRUE(NeedsPolicySnapshots(u));
}

TEST(UncertaintyOptions, SharedKeysFollowTheAgent) {
  RunKeys a;
  UncertaintyOptions u;
  a.task = "FetchReach";
  a.seed = 9;
  a.her_k = 6;
  a.energy_priority.fraction = 0.8;
  a.energy_priority.clip = 0.25;
  a.checkpoint_every = 25;
  a.bayes_lockstep = true;
  a.runs_dir = "/tmp/r";
  a.run_name = "x";
  UncertaintySettings r = ResolveUncertainty(a, u);
  EXPECT_EQ(r.server.network.state_dim, 13);
  EXPECT_EQ(r.server.seed, 9u);
  EXPECT_EQ(r.server.trainer.her_k, 6);
  EXPECT_EQ(r.server.trainer.energy_priority.fraction, 0.8);
  EXPECT_EQ(r.server.trainer.energy_priority.clip, 0.25);
  EXPECT_EQ(r.server.run_id, "x");
  EXPECT_EQ(r.checkpoint, "/tmp/r/x/bayes.bnn");
  EXPECT_EQ(r.checkpoint_every, 25);
  EXPECT_TRUE(r.lockstep);
  // Without HER: no relabelling and uniform draws, as bdrl-launch passed before.
  a.her = false;
  a.bayes_lockstep = false;
  r = ResolveUncertainty(a, u);
  EXPECT_EQ(r.server.trainer.her_k, 0);
  EXPECT_EQ(r.server.trainer.energy_priority.fraction, 0.0);
  EXPECT_FALSE(r.lockstep);
  u.state_dim = 40;
  a.task = "Unknown";
  EXPECT_EQ(ResolveUncertainty(a, u).server.network.state_dim, 40);
  u.state_dim = 0;
  EXPECT_THROW(ResolveUncertainty(a, u), ConfigError);
}

TEST(UncertaintyOptions, ReadRunConfigTakesItsKeysAndLeavesTheAgentsToTheAgent) {
  RunKeys k;
  UncertaintyOptions u;
  // A nested uncertainty: section as a user writes it, run keys, and keys of the agent alone.
  ReadRunConfig(Write("uo_read.yaml",
                      "task: FetchPush\nseed: 7\nher_k: 2\nenergy_priority: 0.8\n"
                      "sac:\n  gamma: 0.95\nbatch_size: 512\nuncertainty:\n  mc_samples: 8\n"
                      "  hidden: [32, 32]\n  fixed_dropout: true\n  lockstep_gap: 1.5\n"),
                &k, &u);
  EXPECT_EQ(k.task, "FetchPush");
  EXPECT_EQ(k.seed, 7);
  EXPECT_EQ(k.her_k, 2);
  EXPECT_EQ(k.energy_priority.fraction, 0.8);
  EXPECT_EQ(u.mc_samples, 8);
  EXPECT_EQ(u.hidden, (std::vector<int>{32, 32}));
  EXPECT_TRUE(u.fixed_dropout);
  EXPECT_EQ(u.lockstep_gap, 1.5);
  EXPECT_EQ(u.batch_size, UncertaintyOptions{}.batch_size);  // batch_size is the agent's key
}

TEST(UncertaintyOptions, UnknownAndBadKeysAreNamed) {
  const auto message = [](const std::string& yaml) {
    RunKeys k;
    UncertaintyOptions u;
    try {
      ReadRunConfig(Write("uo_bad.yaml", yaml), &k, &u);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("uncertainty.mc_sample: 8\n").find("'uncertainty.mc_sample'"),
            std::string::npos);
  EXPECT_NE(message("uncertainty.dropout: lots\n").find("'uncertainty.dropout'"),
            std::string::npos);
  EXPECT_NE(message("seed: high\n").find("'seed'"), std::string::npos);
  EXPECT_EQ(message("sac.gamma: high\n"), "accepted");  // the agent's key: the agent checks it
  for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{
           {"mc_samples", "0"},
           {"dropout", "0.99"},
           {"hidden", "[1, 2, 3, 4, 5, 6, 7, 8, 9]"},
           {"updates_per_episode", "0"},  // with bayes on and the default bayes_lockstep
           {"stats_every", "0"},
           {"return_target", "td"},
           {"action_target", "mean"},
           {"snapshot_every", "0"},
           {"state_dim", "2"}}) {
    EXPECT_NE(message("bayes: true\nuncertainty." + key + ": " + value + "\n")
                  .find("'uncertainty." + key + "'"),
              std::string::npos)
        << key << "=" << value;
  }
  // Without lockstep an unlimited budget is fine.
  EXPECT_EQ(message("bayes: true\nbayes_lockstep: false\nuncertainty.updates_per_episode: 0\n"),
            "accepted");
}

// bdrl-uncertainty --config: the file's settings, the flags over them, a bad key a failed start.
class UncertaintyConfigProcess : public ::testing::Test {
 protected:
  // Starts bdrl-uncertainty with `args` and returns its exit status, its output in *out: a
  // service that logs its start line is stopped with SIGINT and must exit cleanly; one that
  // refuses its config exits by itself. What is checked is the start and the clean stop, not
  // leaks: under ASan the child's exit-time leak check is off, since LeakSanitizer's
  // StopTheWorld can hang at exit on a loaded machine (google/sanitizers #777). A child that
  // neither starts nor exits in 60 s, or does not stop 20 s after SIGINT, is killed, which fails
  // the test instead of hanging it.
  int Run(const std::vector<std::string>& args, std::string* out) {
    const std::string log = ::testing::TempDir() + "/uo_process.log";
    std::remove(log.c_str());  // the last run's start line would read as this one's
    std::vector<std::string> argv{BDRL_BINARY_DIR "/uncertainty_service/bdrl-uncertainty"};
    argv.insert(argv.end(), args.begin(), args.end());
    const char* asan = std::getenv("ASAN_OPTIONS");
    bdrl::testing::ChildProcess child(
        argv, bdrl::testing::ChildOptions{
                  log,
                  log,
                  {"LCM_DEFAULT_URL=memq://",
                   "ASAN_OPTIONS=" + std::string(asan ? asan : "") + ":detect_leaks=0"}});
    int status = 0;
    if (child.WaitForText(log, "bdrl-uncertainty: state_dim", 60.0)) {
      status = child.Stop(SIGINT, 20.0);
    } else if (!child.WaitExit(0.0, &status)) {
      child.Stop(SIGKILL, 1.0);
      *out = ReadFile(log) + "\n(neither a start line nor an exit in 60 s)";
      return -1;
    }
    *out = ReadFile(log);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
};

TEST_F(UncertaintyConfigProcess, StartsFromARunConfigAndFlagsOverride) {
  const std::string config =
      Write("uo_run.yaml",
            "task: FetchReach\nbayes: true\nbayes_lockstep: false\nuncertainty.mc_samples: 6\n"
            "uncertainty.dropout: 0.2\nuncertainty.hidden: [16, 16]\n");
  std::string out;
  EXPECT_EQ(Run({"--config", config}, &out), 0) << out;
  EXPECT_NE(out.find("state_dim 13, T 6, dropout 0.2 (learned), asynchronous"), std::string::npos)
      << out;
  EXPECT_EQ(Run({"--config=" + config, "--mc-samples", "3", "--fixed-dropout", "--lockstep"}, &out),
            0)
      << out;
  EXPECT_NE(out.find("state_dim 13, T 3, dropout 0.2 (fixed), lockstep"), std::string::npos) << out;
  EXPECT_EQ(Run({"--config", config, "--task", "FetchPush"}, &out), 0) << out;
  EXPECT_NE(out.find("state_dim 28, T 6"), std::string::npos) << out;
}

TEST_F(UncertaintyConfigProcess, UnknownOrBadKeyStopsTheStartNamingIt) {
  std::string out;
  EXPECT_EQ(Run({"--config", Write("uo_bad1.yaml", "uncertainty:\n  mc_sampels: 4\n")}, &out), 2);
  EXPECT_NE(out.find("'uncertainty.mc_sampels'"), std::string::npos) << out;
  EXPECT_EQ(Run({"--config", Write("uo_bad2.yaml", "uncertainty.return_hidden: 0\n")}, &out), 2);
  EXPECT_NE(out.find("'uncertainty.return_hidden'"), std::string::npos) << out;
  EXPECT_EQ(Run({"--config", Write("uo_bad3.yaml", "seed: high\n")}, &out), 2);
  EXPECT_NE(out.find("'seed'"), std::string::npos) << out;
}

}  // namespace
}  // namespace bdrl::uncertainty
