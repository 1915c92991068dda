// A run's config.yaml as bdrl-agent writes it: the agent's keys with the uncertainty.* and
// render.* sections, uncertainty.* read back by bdrl-uncertainty's own reader into the same run
// keys and settings.
#include "agent_service/run_schema.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

namespace bdrl::agent {
namespace {

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

void ExpectSameRunKeys(const uncertainty::RunKeys& a, const uncertainty::RunKeys& b) {
  EXPECT_EQ(a.task, b.task);
  EXPECT_EQ(a.runs_dir, b.runs_dir);
  EXPECT_EQ(a.run_name, b.run_name);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.bayes, b.bayes);
  EXPECT_EQ(a.her, b.her);
  EXPECT_EQ(a.her_k, b.her_k);
  EXPECT_EQ(a.energy_priority.fraction, b.energy_priority.fraction);
  EXPECT_EQ(a.energy_priority.clip, b.energy_priority.clip);
  EXPECT_EQ(a.checkpoint_every, b.checkpoint_every);
  EXPECT_EQ(a.bayes_lockstep, b.bayes_lockstep);
}

// bdrl-uncertainty started without a config follows the same defaults as the agent.
TEST(RunSchema, RunKeyDefaultsAreTheAgents) {
  ExpectSameRunKeys(RunKeysOf(AgentOptions{}), uncertainty::RunKeys{});
}

TEST(RunSchema, WrittenConfigReadsBackIntoTheSameRunKeysAndSection) {
  AgentOptions a;
  ServiceOptions services;
  const uncertainty::UncertaintyOptions& u = services.uncertainty;
  ConfigSchema schema = MakeRunSchema(&a, &services);
  // A config with a nested uncertainty: section, as a user writes it.
  schema.Apply(LoadConfigFile(
      Write("rs_nested.yaml",
            "task: FetchPush\nseed: 4\nher_k: 6\nenergy_priority: 0.8\nrun_name: r1\n"
            "uncertainty:\n  mc_samples: 8\n  hidden: [32, 32]\n  fixed_dropout: true\n"
            "  lockstep_gap: 1.5\nrender:\n  nice: 3\n")));
  ValidateRunOptions(a, services);
  const std::string yaml = schema.ToYaml();
  for (const char* line : {"\nuncertainty.mc_samples: 8", "\nuncertainty.hidden: [32, 32]",
                           "\nuncertainty.fixed_dropout: true", "\nuncertainty.lockstep_gap: 1.5",
                           "\nuncertainty.warmup_episodes: 20", "\nuncertainty.stats_every: 5",
                           "\nrender.nice: 3", "\nrender.max_queue: 256"}) {
    EXPECT_NE(yaml.find(line), std::string::npos) << line << "\n" << yaml;
  }
  // The written file, read as bdrl-uncertainty reads it.
  uncertainty::RunKeys k;
  uncertainty::UncertaintyOptions u2;
  uncertainty::ReadRunConfig(Write("rs_flat.yaml", yaml), &k, &u2);
  ExpectSameRunKeys(k, RunKeysOf(a));
  EXPECT_EQ(k.task, "FetchPush");
  EXPECT_EQ(u2.mc_samples, 8);
  EXPECT_EQ(u2.hidden, u.hidden);
  EXPECT_TRUE(u2.fixed_dropout);
  EXPECT_EQ(u2.lockstep_gap, 1.5);
  const uncertainty::UncertaintySettings r = uncertainty::ResolveUncertainty(k, u2);
  EXPECT_EQ(r.server.network.state_dim, 28);
  EXPECT_EQ(r.server.seed, 4u);
  EXPECT_EQ(r.server.trainer.her_k, 6);
  EXPECT_EQ(r.server.run_id, "r1");
}

// The effective configuration bdrl-launch reads is text, flattened as a file would be.
TEST(RunSchema, ConfigTextFlattensAsTheSameFile) {
  const std::string text =
      "task: \"FetchPush\"  # comment\nsac:\n  hidden: [64, 64]\nrender.nice: 4\nrun_name: \"\"\n";
  const FlatConfig flat = ParseConfigText(text, "printed");
  EXPECT_EQ(flat, LoadConfigFile(Write("rs_text.yaml", text)));
  EXPECT_EQ(flat.at("sac.hidden"), "[64, 64]");
  EXPECT_EQ(flat.at("task"), "FetchPush");
  EXPECT_EQ(flat.at("run_name"), "");
  for (const char* bad : {"include: base.yaml\n", "task: [\n"}) {
    try {
      ParseConfigText(bad, "printed");
      ADD_FAILURE() << "accepted " << bad;
    } catch (const ConfigError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("printed: ", 0), 0u) << e.what();
    }
  }
}

TEST(RunSchema, UnknownUncertaintyKeyAndTheLockstepRuleAreNamed) {
  AgentOptions a;
  ServiceOptions services;
  uncertainty::UncertaintyOptions& u = services.uncertainty;
  const ConfigSchema schema = MakeRunSchema(&a, &services);
  try {
    schema.Apply({{"uncertainty.mc_sample", "8"}});
    FAIL() << "accepted an unknown key";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("'uncertainty.mc_sample'"), std::string::npos);
  }
  a.trainer.bayes = true;
  u.updates_per_episode = 0;
  try {
    ValidateRunOptions(a, services);
    FAIL() << "accepted an unlimited budget with bayes_lockstep";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("'uncertainty.updates_per_episode'"), std::string::npos);
  }
  a.bayes_lockstep = false;
  EXPECT_NO_THROW(ValidateRunOptions(a, services));
  services.render.max_queue = 0;
  try {
    ValidateRunOptions(a, services);
    FAIL() << "accepted an empty render queue";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("'render.max_queue'"), std::string::npos);
  }
}

// What --bayes on does: `auto` is the screened bonus for the off-policy algorithms and the
// selector for PPO; a key the config names wins over the preset; a plain run is untouched and
// its config.yaml keeps the keys' own defaults.
AgentOptions Resolved(const FlatConfig& flat) {
  AgentOptions a;
  ServiceOptions services;
  const ConfigSchema schema = MakeRunSchema(&a, &services);
  ApplyRunConfig(flat, schema, &a, services);
  return a;
}

TEST(RunSchema, BayesOnResolvesToTheBonusOffPolicyAndTheSelectorForPpo) {
  for (const char* algo : {"sac", "ddpg", "td3"}) {
    const TrainerConfig t = Resolved({{"algorithm", algo}, {"bayes", "on"}}).trainer;
    EXPECT_EQ(t.bayes_mechanism, "bonus") << algo;
    EXPECT_EQ(t.bayes_exploration, "policy") << algo;
    EXPECT_DOUBLE_EQ(t.bayes_bonus, 0.3) << algo;
    EXPECT_EQ(t.bayes_eval, "policy") << algo;
  }
  const TrainerConfig ppo = Resolved({{"algorithm", "ppo"}, {"bayes", "on"}}).trainer;
  EXPECT_EQ(ppo.bayes_mechanism, "selector");
  EXPECT_EQ(ppo.bayes_exploration, "replaced");
  EXPECT_EQ(ppo.bayes_bonus, 0.0);
  EXPECT_EQ(ppo.bayes_eval, "selector");
  const TrainerConfig selector =
      Resolved({{"algorithm", "sac"}, {"bayes", "on"}, {"bayes_mechanism", "selector"}}).trainer;
  EXPECT_EQ(selector.bayes_exploration, "replaced");
  EXPECT_EQ(selector.bayes_bonus, 0.0);
  EXPECT_EQ(selector.bayes_eval, "selector");
  // A named key wins; the others still come from the preset.
  const TrainerConfig given =
      Resolved({{"algorithm", "sac"}, {"bayes", "on"}, {"bayes_bonus", "0.1"}}).trainer;
  EXPECT_DOUBLE_EQ(given.bayes_bonus, 0.1);
  EXPECT_EQ(given.bayes_exploration, "policy");
  const TrainerConfig plain = Resolved({{"algorithm", "sac"}, {"bayes", "off"}}).trainer;
  EXPECT_EQ(plain.bayes_mechanism, "auto");
  EXPECT_EQ(plain.bayes_exploration, "replaced");
  EXPECT_EQ(plain.bayes_bonus, 0.0);
  EXPECT_EQ(plain.bayes_eval, "selector");
}

TEST(RunSchema, BayesMechanismErrorsNameTheKey) {
  for (const FlatConfig& flat :
       {FlatConfig{{"algorithm", "sac"}, {"bayes", "on"}, {"bayes_mechanism", "greedy"}},
        FlatConfig{{"algorithm", "ppo"}, {"bayes", "on"}, {"bayes_mechanism", "bonus"}}}) {
    try {
      Resolved(flat);
      FAIL() << "accepted bayes_mechanism " << flat.at("bayes_mechanism");
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("'bayes_mechanism'"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace bdrl::agent
