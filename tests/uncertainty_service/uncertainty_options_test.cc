// The uncertainty.* section of a run's config.yaml and bdrl-uncertainty --config.
#include "uncertainty_service/uncertainty_options.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

namespace bdrl::uncertainty {
namespace {

using agent::AgentOptions;
using agent::ConfigError;

std::string Read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(UncertaintyOptions, DefaultsAreTheServiceDefaults) {
  AgentOptions a;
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
}

TEST(UncertaintyOptions, SharedKeysFollowTheAgent) {
  AgentOptions a;
  UncertaintyOptions u;
  a.task = "FetchReach";
  a.trainer.seed = 9;
  a.trainer.her_k = 6;
  a.trainer.energy_priority.fraction = 0.8;
  a.trainer.energy_priority.clip = 0.25;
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
  a.trainer.her = false;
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

TEST(UncertaintyOptions, RunConfigYamlRoundTripsTheSection) {
  AgentOptions a;
  UncertaintyOptions u;
  agent::ConfigSchema schema = MakeRunSchema(&a, &u);
  // A config with a nested uncertainty: section, as a user writes it.
  schema.Apply(
      agent::LoadConfigFile(Write("uo_nested.yaml",
                                  "task: FetchReach\nuncertainty:\n  mc_samples: 8\n  hidden: [32, "
                                  "32]\n  fixed_dropout: true\n  lockstep_gap: 1.5\n")));
  EXPECT_EQ(u.mc_samples, 8);
  EXPECT_EQ(u.hidden, (std::vector<int>{32, 32}));
  const std::string yaml = schema.ToYaml();
  for (const char* line : {"\nuncertainty.mc_samples: 8", "\nuncertainty.hidden: [32, 32]",
                           "\nuncertainty.fixed_dropout: true", "\nuncertainty.lockstep_gap: 1.5",
                           "\nuncertainty.warmup_episodes: 20", "\nuncertainty.stats_every: 5"}) {
    EXPECT_NE(yaml.find(line), std::string::npos) << line << "\n" << yaml;
  }
  // The written file (flat keys) gives the same settings back.
  AgentOptions a2;
  UncertaintyOptions u2;
  MakeRunSchema(&a2, &u2).Apply(agent::LoadConfigFile(Write("uo_flat.yaml", yaml)));
  EXPECT_EQ(u2.mc_samples, 8);
  EXPECT_EQ(u2.hidden, u.hidden);
  EXPECT_TRUE(u2.fixed_dropout);
  EXPECT_EQ(u2.lockstep_gap, 1.5);
  EXPECT_EQ(a2.task, "FetchReach");
}

TEST(UncertaintyOptions, UnknownAndBadKeysAreNamed) {
  AgentOptions a;
  UncertaintyOptions u;
  const agent::ConfigSchema schema = MakeRunSchema(&a, &u);
  try {
    schema.Apply({{"uncertainty.mc_sample", "8"}});
    FAIL() << "accepted an unknown key";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("'uncertainty.mc_sample'"), std::string::npos);
  }
  try {
    schema.Apply({{"uncertainty.dropout", "lots"}});
    FAIL() << "accepted a bad number";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("'uncertainty.dropout'"), std::string::npos);
  }
  for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{
           {"mc_samples", "0"},
           {"dropout", "0.99"},
           {"hidden", "[1, 2, 3, 4, 5, 6, 7, 8, 9]"},
           {"updates_per_episode", "0"},  // with the defaults bayes_lockstep true and bayes on
           {"stats_every", "0"},
           {"state_dim", "2"}}) {
    AgentOptions a3;
    UncertaintyOptions u3;
    a3.trainer.bayes = true;
    MakeRunSchema(&a3, &u3).Apply({{"uncertainty." + key, value}});
    try {
      ValidateUncertaintyOptions(a3, u3);
      ADD_FAILURE() << key << "=" << value << " accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("'uncertainty." + key + "'"), std::string::npos)
          << e.what();
    }
  }
}

// bdrl-uncertainty --config: the file's settings, the flags over them, a bad key a failed start.
class UncertaintyConfigProcess : public ::testing::Test {
 protected:
  // Runs bdrl-uncertainty for about a second (SIGINT then); its exit status, output in *out.
  int Run(const std::string& args, std::string* out) {
    const std::string log = ::testing::TempDir() + "/uo_process.log";
    const std::string cmd =
        "LCM_DEFAULT_URL=memq:// timeout --preserve-status -s INT 1.5 " BDRL_BINARY_DIR
        "/uncertainty_service/bdrl-uncertainty " +
        args + " > " + log + " 2>&1";
    const int status = std::system(cmd.c_str());
    *out = Read(log);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
};

TEST_F(UncertaintyConfigProcess, StartsFromARunConfigAndFlagsOverride) {
  const std::string config =
      Write("uo_run.yaml",
            "task: FetchReach\nbayes: true\nbayes_lockstep: false\nuncertainty.mc_samples: 6\n"
            "uncertainty.dropout: 0.2\nuncertainty.hidden: [16, 16]\n");
  std::string out;
  EXPECT_EQ(Run("--config " + config, &out), 0) << out;
  EXPECT_NE(out.find("state_dim 13, T 6, dropout 0.2 (learned), asynchronous"), std::string::npos)
      << out;
  EXPECT_EQ(Run("--config=" + config + " --mc-samples 3 --fixed-dropout --lockstep", &out), 0)
      << out;
  EXPECT_NE(out.find("state_dim 13, T 3, dropout 0.2 (fixed), lockstep"), std::string::npos) << out;
  EXPECT_EQ(Run("--config " + config + " --task FetchPush", &out), 0) << out;
  EXPECT_NE(out.find("state_dim 28, T 6"), std::string::npos) << out;
}

TEST_F(UncertaintyConfigProcess, UnknownOrBadKeyStopsTheStartNamingIt) {
  std::string out;
  EXPECT_EQ(Run("--config " + Write("uo_bad1.yaml", "uncertainty:\n  mc_sampels: 4\n"), &out), 2);
  EXPECT_NE(out.find("'uncertainty.mc_sampels'"), std::string::npos) << out;
  EXPECT_EQ(Run("--config " + Write("uo_bad2.yaml", "uncertainty.return_hidden: 0\n"), &out), 2);
  EXPECT_NE(out.find("'uncertainty.return_hidden'"), std::string::npos) << out;
  EXPECT_EQ(Run("--config " + Write("uo_bad3.yaml", "sac.gamma: high\n"), &out), 2);
  EXPECT_NE(out.find("'sac.gamma'"), std::string::npos) << out;
}

}  // namespace
}  // namespace bdrl::uncertainty
