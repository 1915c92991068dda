// The Trainer library on the point-mass task: determinism, checkpoints, what it publishes,
// and a short SAC + HER run that learns. No LCM.
#include "agent_service/trainer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>

#include "agent_service/agent_options.h"
#include "agent_service/algorithms/ddpg.h"
#include "agent_service/algorithms/ppo.h"
#include "agent_service/algorithms/sac.h"
#include "agent_service/algorithms/td3.h"
#include "agent_service/algorithms/tqc.h"
#include "agent_service/point_mass_env.h"
#include "common/config_schema.h"
#include "common/nn/serialize.h"

namespace bdrl::agent {
namespace {

struct Recorder : TrainerObserver {
  void OnEpisode(const episode_summary_t& s, const episode_data_t* d) override {
    summaries.push_back(s);
    if (d) data.push_back(*d);
  }
  void OnTrainStats(const training_stats_t& s) override { stats.push_back(s); }
  void OnEvaluation(const evaluation_result_t& r) override { evals.push_back(r); }
  void OnPolicySnapshot(const policy_snapshot_t& s) override { snapshots.push_back(s); }
  std::vector<policy_snapshot_t> snapshots;
  std::vector<episode_summary_t> summaries;
  std::vector<episode_data_t> data;
  std::vector<training_stats_t> stats;
  std::vector<evaluation_result_t> evals;
};

TrainerConfig SmallConfig() {
  TrainerConfig c;
  c.run_id = "test-run";
  c.seed = 3;
  c.episodes = 400;
  c.batch_size = 64;
  c.updates_per_step = 0.5;
  return c;
}

SacConfig SmallSac() {
  SacConfig s;
  s.hidden = {64, 64};
  return s;
}

std::unique_ptr<Trainer> MakeTrainer(PointMassEnv& env, TrainerObserver* observer,
                                     const TrainerConfig& config = SmallConfig()) {
  const int in = env.spec().obs_dim + env.spec().goal_dim;
  return std::make_unique<Trainer>(config, env,
                                   std::make_unique<Sac>(in, env.spec().action_dim, SmallSac(), 3),
                                   nullptr, observer);
}

TEST(TrainerTest, SameSeedSameReturns) {
  PointMassEnv env_a({}), env_b({});
  auto a = MakeTrainer(env_a, nullptr);
  auto b = MakeTrainer(env_b, nullptr);
  a->Train(6);
  b->Train(6);
  ASSERT_EQ(a->returns().size(), 12u);
  EXPECT_EQ(a->returns(), b->returns());
}

TEST(TrainerTest, EnergyPriorityIsDeterministicAndChangesTraining) {
  TrainerConfig ebp = SmallConfig();
  ebp.energy_priority.fraction = 0.8;
  PointMassEnv env_a({}), env_b({}), env_u({});
  auto a = MakeTrainer(env_a, nullptr, ebp);
  auto b = MakeTrainer(env_b, nullptr, ebp);
  auto uniform = MakeTrainer(env_u, nullptr);
  a->Train(6);
  b->Train(6);
  uniform->Train(6);
  EXPECT_EQ(a->returns(), b->returns());
  EXPECT_NE(a->returns(), uniform->returns());  // the prioritised draws reach the updates
}

TEST(TrainerTest, PublishesConsistentEpisodesAndStats) {
  PointMassEnv env({});
  Recorder rec;
  auto trainer = MakeTrainer(env, &rec);
  trainer->Train(3);
  ASSERT_EQ(rec.summaries.size(), 6u);
  ASSERT_EQ(rec.data.size(), 6u);
  EXPECT_EQ(rec.stats.size(), 3u);
  EXPECT_EQ(trainer->env_steps(), 6 * env.spec().max_steps);
  const rl::RewardFunction reward = env.reward_function();
  for (size_t e = 0; e < rec.data.size(); ++e) {
    const auto& d = rec.data[e];
    EXPECT_EQ(d.run_id, "test-run");
    EXPECT_EQ(d.num_states, d.num_steps + 1);
    double sum = 0.0;
    for (int t = 0; t < d.num_steps; ++t) {
      float r = 0.0f;
      // r_t is the reward of ag_{t+1} against g (what HER recomputes).
      reward(d.achieved_goal[static_cast<size_t>(t + 1)].data(), d.desired_goal, 1, 2, &r);
      EXPECT_EQ(d.reward[static_cast<size_t>(t)], r) << "episode " << e << " t " << t;
      sum += d.reward[static_cast<size_t>(t)];
    }
    EXPECT_EQ(rec.summaries[e].episode_return, sum);
    EXPECT_EQ(rec.summaries[e].episode, static_cast<int64_t>(e));
  }
}

TEST(TrainerTest, PolicySnapshotsCarryTheTargetNetworksAndDrawNothing) {
  TrainerConfig c = SmallConfig();
  c.policy_snapshot_every = 4;
  PointMassEnv env_a({}), env_b({});
  Recorder with, without;
  auto a = MakeTrainer(env_a, &with, c);
  auto b = MakeTrainer(env_b, &without);
  a->Train(6);  // 12 episodes of 2 envs
  b->Train(6);
  EXPECT_EQ(a->returns(), b->returns());
  EXPECT_TRUE(without.snapshots.empty());
  // After the first update (episode 2), then at episodes 4, 8 and 12.
  ASSERT_EQ(with.snapshots.size(), 4u);
  const int in = env_a.spec().obs_dim + env_a.spec().goal_dim, k = env_a.spec().action_dim;
  int64_t last = 0;
  for (const policy_snapshot_t& s : with.snapshots) {
    EXPECT_EQ(s.run_id, "test-run");
    EXPECT_EQ(s.algorithm, "sac");
    EXPECT_GT(s.counter, last);
    last = s.counter;
    EXPECT_EQ(s.actor_sizes, (std::vector<int>{in, 64, 64, 2 * k}));
    EXPECT_EQ(s.critic_sizes, (std::vector<int>{in + k, 64, 64, 1}));
    EXPECT_EQ(s.num_critics, 2);
    const int64_t actor = in * 64 + 64 + 64 * 64 + 64 + 64 * 2 * k + 2 * k;
    const int64_t critic = (in + k) * 64 + 64 + 64 * 64 + 64 + 64 + 1;
    EXPECT_EQ(s.num_params, actor + 2 * critic);
    EXPECT_EQ(s.params.size(), static_cast<size_t>(s.num_params));
    EXPECT_EQ(s.obs_mean.size(), static_cast<size_t>(env_a.spec().obs_dim));
    EXPECT_EQ(s.gamma, SmallSac().gamma);
  }
  EXPECT_EQ(with.snapshots[0].episode, 2);
  EXPECT_EQ(with.snapshots[3].episode, 12);
}

// The point-mass task whose Step calls numbered in `lose` (from 0) step and then throw
// EpisodesLostError, as LcmVectorEnv does when a restarted bdrl-sim holds no episode.
class LosingEnv : public PointMassEnv {
 public:
  explicit LosingEnv(std::set<int64_t> lose, bool always = false)
      : PointMassEnv({}), lose_(std::move(lose)), always_(always) {}
  void Step(const double* actions) override {
    PointMassEnv::Step(actions);
    if (always_ || lose_.count(steps_++) > 0) throw EpisodesLostError("env 1 lost its episode");
  }

 private:
  std::set<int64_t> lose_;
  bool always_;
  int64_t steps_ = 0;
};

struct DiscardRecorder : Recorder {
  void OnEpisodesDiscarded(int count, const std::string& reason) override {
    discards.emplace_back(count, reason);
  }
  std::vector<std::pair<int, std::string>> discards;
};

TEST(TrainerTest, LostEpisodesAreDiscardedAndRunAgain) {
  // 20 steps per batch: call 25 is step 5 of the second batch (episodes 2 and 3), which then
  // runs again as calls 26-45; the other three batches take calls up to 85, so call 90 is
  // step 4 of the final evaluation's batch after 8 episodes (eval_every 8 adds none after the
  // last batch).
  TrainerConfig config = SmallConfig();
  config.episodes = 8;
  config.eval_every = 8;
  config.eval_episodes = 2;
  LosingEnv env({25, 90});
  DiscardRecorder rec;
  const int in = env.spec().obs_dim + env.spec().goal_dim;
  Trainer trainer(config, env, std::make_unique<Sac>(in, env.spec().action_dim, SmallSac(), 3),
                  nullptr, &rec);
  trainer.Train();
  EXPECT_TRUE(rec.evals.empty()) << "an evaluation after the last batch, before the final one";
  trainer.Evaluate(config.eval_episodes);
  EXPECT_EQ(trainer.episodes_done(), 8);
  EXPECT_EQ(trainer.discarded_episodes(), 4);  // the two envs of two batches
  ASSERT_EQ(rec.discards.size(), 2u);
  for (const auto& [count, reason] : rec.discards) {
    EXPECT_EQ(count, 2);
    EXPECT_EQ(reason, "env 1 lost its episode");
  }
  // Every training episode published once, whole; only whole episodes counted as steps.
  std::map<int64_t, int> training;
  int evaluation = 0;
  for (const auto& s : rec.summaries) {
    if (s.evaluation) {
      ++evaluation;
    } else {
      ++training[s.episode];
    }
  }
  EXPECT_EQ(training.size(), 8u);
  for (int64_t e = 0; e < 8; ++e) EXPECT_EQ(training[e], 1) << "episode " << e;
  for (const auto& d : rec.data) EXPECT_EQ(d.num_steps, env.spec().max_steps);
  EXPECT_EQ(evaluation, 2);
  ASSERT_EQ(rec.evals.size(), 1u);
  EXPECT_EQ(rec.evals[0].num_episodes, 2);
  EXPECT_EQ(trainer.env_steps(), 8 * env.spec().max_steps);
  EXPECT_EQ(trainer.returns().size(), 8u);
}

TEST(TrainerTest, EnvsThatKeepLosingTheirEpisodesStopTheRun) {
  LosingEnv env({}, true);
  DiscardRecorder rec;
  auto trainer =
      std::make_unique<Trainer>(SmallConfig(), env,
                                std::make_unique<Sac>(env.spec().obs_dim + env.spec().goal_dim,
                                                      env.spec().action_dim, SmallSac(), 3),
                                nullptr, &rec);
  EXPECT_THROW(trainer->Train(1), std::runtime_error);
  EXPECT_EQ(trainer->discarded_episodes(), 2 * kMaxLostBatches);
  EXPECT_EQ(rec.discards.size(), static_cast<size_t>(kMaxLostBatches));
  EXPECT_TRUE(rec.summaries.empty());
  EXPECT_EQ(trainer->episodes_done(), 0);
}

TEST(TrainerTest, CheckpointRoundTripRestoresPolicyAndCounters) {
  const std::string path = ::testing::TempDir() + "/trainer_ckpt.bnn";
  PointMassEnv env_a({}), env_b({});
  auto a = MakeTrainer(env_a, nullptr);
  a->Train(4);
  a->SaveCheckpoint(path);
  auto b = MakeTrainer(env_b, nullptr);
  b->LoadCheckpoint(path);
  EXPECT_EQ(b->episodes_done(), a->episodes_done());
  EXPECT_EQ(b->env_steps(), a->env_steps());
  const auto ra = a->Evaluate(6);
  const auto rb = b->Evaluate(6);
  EXPECT_EQ(ra.mean_return, rb.mean_return);  // same deterministic policy, same eval seeds
  EXPECT_EQ(ra.success_rate, rb.success_rate);
}

TEST(TrainerTest, ResumedRunContinuesBitForBit) {
  const std::string path = ::testing::TempDir() + "/trainer_resume.bnn";
  PointMassEnv env_a({}), env_b({});
  auto a = MakeTrainer(env_a, nullptr);
  a->Train(4);  // past learning_starts: the replay and the update stream are in use
  a->SaveCheckpoint(path);
  a->Train(4);
  auto b = MakeTrainer(env_b, nullptr);
  b->LoadCheckpoint(path);
  b->Train(4);
  ASSERT_EQ(a->returns().size(), 16u);
  EXPECT_EQ(b->returns(), a->returns());  // the first 8 restored, the next 8 recomputed
  EXPECT_EQ(b->successes(), a->successes());
  EXPECT_EQ(b->env_steps(), a->env_steps());
  const auto ra = a->Evaluate(6);
  const auto rb = b->Evaluate(6);
  EXPECT_EQ(ra.mean_return, rb.mean_return);
}

// The same for every algorithm, with the grid's energy-based prioritisation: each one's own
// streams (DDPG/TD3 action noise and random actions, TD3 target noise, SAC/TQC sampling, PPO's
// rollout and minibatch order) and the replay's priorities are in the checkpoint.
TEST(TrainerTest, ResumedRunOfEveryAlgorithmContinuesBitForBit) {
  const std::string path = ::testing::TempDir() + "/trainer_resume_each.bnn";
  for (const std::string algorithm : {"ddpg", "td3", "sac", "tqc", "ppo"}) {
    TrainerConfig config = SmallConfig();
    config.algorithm = algorithm == "tqc" ? "sac" : algorithm;
    config.energy_priority.fraction = algorithm == "ppo" ? 0.0 : 0.8;
    const auto make = [&](PointMassEnv& env) {
      const int in = env.spec().obs_dim + env.spec().goal_dim, act = env.spec().action_dim;
      std::unique_ptr<OffPolicyAlgorithm> off;
      std::unique_ptr<OnPolicyAlgorithm> on;
      if (algorithm == "ddpg") {
        DdpgConfig c;
        c.hidden = {32, 32};
        off = std::make_unique<Ddpg>(in, act, c, 3);
      } else if (algorithm == "td3") {
        Td3Config c;
        c.hidden = {32, 32};
        off = std::make_unique<Td3>(in, act, c, 3);
      } else if (algorithm == "sac") {
        off = std::make_unique<Sac>(in, act, SmallSac(), 3);
      } else if (algorithm == "tqc") {
        SacConfig c = SmallSac();
        c.quantiles = 5;
        c.drop_per_net = 1;
        off = std::make_unique<Tqc>(in, act, c, 3);
      } else {
        PpoConfig c;
        c.hidden = {32, 32};
        on = std::make_unique<Ppo>(in, act, c, 3);
      }
      return std::make_unique<Trainer>(config, env, std::move(off), std::move(on), nullptr);
    };
    PointMassEnv env_a({}), env_b({});
    auto a = make(env_a);
    a->Train(4);
    a->SaveCheckpoint(path);
    a->Train(6);
    auto b = make(env_b);
    b->LoadCheckpoint(path);
    b->Train(6);
    ASSERT_EQ(a->returns().size(), 20u) << algorithm;
    EXPECT_EQ(b->returns(), a->returns()) << algorithm;
    EXPECT_EQ(b->successes(), a->successes()) << algorithm;
    EXPECT_EQ(a->Evaluate(4).mean_return, b->Evaluate(4).mean_return) << algorithm;
  }
  std::remove(path.c_str());
}

TEST(TrainerTest, SummariesAndEvaluationResultsShareOneRecordSequence) {
  PointMassEnv env({});
  Recorder rec;
  auto trainer = MakeTrainer(env, &rec);
  trainer->BeginTimeline(1700000000000000);
  trainer->Train(2);     // 4 training episodes: records 0-3
  trainer->Evaluate(3);  // 2 batches of 2 episodes (4-7), then the result (8)
  ASSERT_EQ(rec.summaries.size(), 8u);
  for (size_t i = 0; i < rec.summaries.size(); ++i) {
    EXPECT_EQ(rec.summaries[i].record, static_cast<int64_t>(i));
    EXPECT_EQ(rec.summaries[i].timeline, 1700000000000000);
    EXPECT_EQ(rec.summaries[i].timeline_start, 0);
  }
  ASSERT_EQ(rec.evals.size(), 1u);
  EXPECT_EQ(rec.evals[0].record, 8);
  EXPECT_EQ(rec.evals[0].timeline, 1700000000000000);
  EXPECT_EQ(trainer->records(), 9);
}

// A resume continues the numbers where its checkpoint stopped, in a new timeline that starts
// there; what the killed process numbered after the checkpoint is what the logger abandons.
TEST(TrainerTest, CheckpointKeepsTheRecordCountAndTimeline) {
  const std::string path = ::testing::TempDir() + "/trainer_records.bnn";
  PointMassEnv env_a({}), env_b({});
  Recorder rec_b;
  auto a = MakeTrainer(env_a, nullptr);
  a->BeginTimeline(1700000000000000);
  a->Train(2);
  a->Evaluate(2);
  a->SaveCheckpoint(path);  // 4 episodes, 2 evaluation episodes, 1 result
  a->Train(1);
  auto b = MakeTrainer(env_b, &rec_b);
  b->LoadCheckpoint(path);
  EXPECT_EQ(b->records(), 7);
  EXPECT_EQ(b->timeline(), 1700000000000000);
  b->BeginTimeline(b->timeline() + 5);
  b->Train(1);
  ASSERT_EQ(rec_b.summaries.size(), 2u);
  EXPECT_EQ(rec_b.summaries[0].record, 7);
  EXPECT_EQ(rec_b.summaries[0].timeline, 1700000000000005);
  EXPECT_EQ(rec_b.summaries[0].timeline_start, 7);
  EXPECT_EQ(rec_b.summaries[0].episode, 4);
  b->RestartRecords();  // a run folder of its own
  b->BeginTimeline(b->timeline() + 1);
  EXPECT_EQ(b->Evaluate(2).record, 2);
  EXPECT_EQ(rec_b.summaries.back().timeline_start, 0);
}

// Checkpoints written before records were numbered lack the two entries; they still resume.
TEST(TrainerTest, CheckpointWithoutRecordEntriesLoadsWithCountZero) {
  const std::string path = ::testing::TempDir() + "/trainer_unnumbered.bnn";
  PointMassEnv env_a({}), env_b({});
  auto a = MakeTrainer(env_a, nullptr);
  a->BeginTimeline(1700000000000000);
  a->Train(2);
  a->SaveCheckpoint(path);
  // Copy every entry but the record ones into a file of their own.
  std::vector<nn::TensorInfo> info = nn::ReadTensorInfo(path);
  std::vector<nn::Matrix> matrices(info.size());
  std::vector<std::vector<int64_t>> ints(info.size());
  std::vector<std::vector<uint64_t>> uints(info.size());
  std::vector<nn::NamedTensor> all, kept;
  for (size_t i = 0; i < info.size(); ++i) {
    const nn::TensorInfo& t = info[i];
    if (t.dtype == nn::DType::kFloat32) {
      matrices[i].resize(t.shape[0], t.shape[1]);
      all.emplace_back(t.name, &matrices[i]);
    } else if (t.dtype == nn::DType::kInt64) {
      ints[i].resize(t.size());
      all.push_back(nn::NamedTensor::Int64(t.name, &ints[i]));
    } else {
      uints[i].resize(t.size());
      all.push_back(nn::NamedTensor::Uint64(t.name, &uints[i]));
    }
    if (t.name != "trainer.records" && t.name != "trainer.timeline") kept.push_back(all.back());
  }
  nn::LoadTensors(path, all);
  ASSERT_EQ(kept.size() + 2, all.size());
  nn::SaveTensors(path, kept);
  auto b = MakeTrainer(env_b, nullptr);
  b->LoadCheckpoint(path);
  EXPECT_EQ(b->episodes_done(), 4);
  EXPECT_EQ(b->records(), 0);
  EXPECT_EQ(b->timeline(), 0);
}

TEST(TrainerTest, CheckpointOfAnOlderFormatIsRejected) {
  // An empty file of format v1 (float32 entries only), checksum and all.
  const std::string path = ::testing::TempDir() + "/trainer_v1.bnn";
  std::string bytes = "BDRLNN01";
  for (std::uint32_t v : {1u, 0u}) {
    for (int i = 0; i < 4; ++i) bytes.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
  }
  const std::uint32_t crc = nn::Crc32(bytes.data(), bytes.size());
  for (int i = 0; i < 4; ++i) bytes.push_back(static_cast<char>((crc >> (8 * i)) & 0xffu));
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  PointMassEnv env({});
  auto trainer = MakeTrainer(env, nullptr);
  try {
    trainer->LoadCheckpoint(path);
    FAIL() << "a v1 checkpoint loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": checkpoint format v1; this build reads v2"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(trainer->episodes_done(), 0);
}

TEST(TrainerTest, CorruptCheckpointThrowsAndLeavesTrainerUnchanged) {
  const std::string path = ::testing::TempDir() + "/trainer_bad.bnn";
  PointMassEnv env({});
  auto trainer = MakeTrainer(env, nullptr);
  trainer->Train(2);
  trainer->SaveCheckpoint(path);
  std::filesystem::resize_file(path, std::filesystem::file_size(path) / 2);
  PointMassEnv env2({});
  auto fresh = MakeTrainer(env2, nullptr);
  try {
    fresh->LoadCheckpoint(path);
    FAIL() << "a truncated checkpoint loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
  }
  EXPECT_EQ(fresh->episodes_done(), 0);
}

// Records the grasped flags each Reset receives; the point mass itself starts as always.
class GraspRecordingEnv : public PointMassEnv {
 public:
  GraspRecordingEnv() : PointMassEnv({}) {}
  void Reset(const std::vector<int64_t>& seeds, bool record, int64_t episode,
             const std::vector<uint8_t>& grasped) override {
    resets.push_back(grasped);
    PointMassEnv::Reset(seeds, record, episode, {});
  }
  std::vector<std::vector<uint8_t>> resets;
};

// Records the labels of the recorded episodes as the videos name them: (evaluation, episode
// within it, training episode count, env index).
class LabelRecordingEnv : public PointMassEnv {
 public:
  LabelRecordingEnv() : PointMassEnv({}) {}
  void SetRecordLabel(int32_t evaluation, int32_t eval_episode, const std::string& algorithm,
                      bool bayes) override {
    evaluation_ = evaluation;
    eval_episode_ = eval_episode;
    algorithm_ = algorithm;
    bayes_ = bayes;
  }
  void Reset(const std::vector<int64_t>& seeds, bool record, int64_t episode,
             const std::vector<uint8_t>& grasped) override {
    for (int i = 0; record && i < static_cast<int>(seeds.size()); ++i) {
      recorded.push_back({evaluation_, eval_episode_ + i, episode, i});
    }
    PointMassEnv::Reset(seeds, record, episode, grasped);
  }
  std::vector<std::array<int64_t, 4>> recorded;
  std::string algorithm_;
  bool bayes_ = true;

 private:
  int32_t evaluation_ = -1, eval_episode_ = -1;
};

TEST(TrainerTest, RecordedEpisodesCarryDistinctVideoLabels) {
  TrainerConfig config = SmallConfig();
  config.episodes = 40;
  config.record_every = 3;
  config.record_eval = true;
  config.eval_every = 20;
  config.eval_episodes = 5;
  LabelRecordingEnv env;
  auto trainer = MakeTrainer(env, nullptr, config);
  trainer->Train();
  trainer->Evaluate(config.eval_episodes);  // the final one; the periodic one at 40 is left out
  const int n = env.spec().num_envs;
  const int per_eval = (config.eval_episodes + n - 1) / n * n;
  const int training = static_cast<int>((config.episodes / n + 2) / 3) * n;
  ASSERT_EQ(static_cast<int>(env.recorded.size()), training + 2 * per_eval);
  std::set<std::array<int64_t, 4>> distinct(env.recorded.begin(), env.recorded.end());
  EXPECT_EQ(distinct.size(), env.recorded.size());
  // The periodic evaluation after 20 episodes is the first, the final one after 40 the second.
  const auto& last = env.recorded.back();
  EXPECT_EQ(last[0], 2);
  EXPECT_EQ(last[1], per_eval - 1);
  EXPECT_EQ(last[2], config.episodes);
  int periodic = 0;
  for (const auto& label : env.recorded) {
    if (label[0] != 1) continue;
    ++periodic;
    EXPECT_EQ(label[2], config.eval_every);
  }
  EXPECT_EQ(periodic, per_eval);
  EXPECT_EQ(env.algorithm_, config.algorithm);
  EXPECT_EQ(env.bayes_, config.bayes);
}

// record_eval_episodes: only the first batches of each evaluation, up to N episodes, are recorded.
TEST(TrainerTest, RecordEvalEpisodesRecordsTheFirstOfEachEvaluationOnly) {
  TrainerConfig config = SmallConfig();
  config.episodes = 40;
  config.record_eval = true;
  config.record_eval_episodes = 2;
  config.eval_every = 20;
  config.eval_episodes = 6;
  LabelRecordingEnv env;
  auto trainer = MakeTrainer(env, nullptr, config);
  trainer->Train();                         // one periodic evaluation, after 20 episodes
  trainer->Evaluate(config.eval_episodes);  // the final one
  const int n = env.spec().num_envs;
  const int per_eval = (config.record_eval_episodes + n - 1) / n * n;
  ASSERT_EQ(static_cast<int>(env.recorded.size()), 2 * per_eval);  // two evaluations, no training
  for (const auto& label : env.recorded) EXPECT_LT(label[1], per_eval);  // episodes 0.. of each
}

TEST(TrainerTest, GraspStartFlagsTrainingEpisodesOnlyAndKeepsTheirReturnsApart) {
  TrainerConfig config = SmallConfig();
  config.episodes = 60;
  config.grasp_start = 0.5;
  GraspRecordingEnv env;
  Recorder rec;
  auto trainer = MakeTrainer(env, &rec, config);
  trainer->Train();
  const size_t training_resets = env.resets.size();
  trainer->Evaluate(6);
  int grasped = 0;
  for (const auto& s : rec.summaries) {
    if (s.evaluation) {
      EXPECT_FALSE(s.grasped_start);
      continue;
    }
    EXPECT_EQ(s.grasped_start, trainer->StartsGrasped(s.episode)) << s.episode;
    grasped += s.grasped_start ? 1 : 0;
  }
  // About half, and the flags the env received are the summaries' flags.
  EXPECT_GT(grasped, 15);
  EXPECT_LT(grasped, 45);
  EXPECT_EQ(trainer->grasped_episodes(), grasped);
  EXPECT_EQ(static_cast<int64_t>(trainer->returns().size()) + grasped, trainer->episodes_done());
  int flagged = 0;
  for (size_t r = 0; r < env.resets.size(); ++r) {
    for (uint8_t g : env.resets[r]) flagged += g;
    if (r >= training_resets) {  // evaluation resets ask for standard starts only
      for (uint8_t g : env.resets[r]) EXPECT_EQ(g, 0);
    }
  }
  EXPECT_EQ(flagged, grasped);
  // Deterministic in (seed, episode); grasp_start 0 never asks for it.
  auto again = MakeTrainer(env, nullptr, config);
  config.grasp_start = 0.0;
  auto never = MakeTrainer(env, nullptr, config);
  for (int64_t e = 0; e < 60; ++e) {
    EXPECT_EQ(again->StartsGrasped(e), trainer->StartsGrasped(e));
    EXPECT_FALSE(never->StartsGrasped(e));
  }
}

TEST(TrainerTest, SacHerLearnsThePointMassTask) {
  PointMassEnv env({});
  Recorder rec;
  TrainerConfig c = SmallConfig();
  c.episodes = 160;
  c.eval_every = 40;
  c.eval_episodes = 20;
  auto trainer = MakeTrainer(env, &rec, c);
  trainer->Train();
  ASSERT_FALSE(rec.evals.empty());
  EXPECT_GE(rec.evals.back().success_rate, 0.9);
}

// Passes the policy's action through, or replaces it with a fixed action from "Bayes".
struct FixedSelector : rl::ActionSelector {
  bool Select(const float*, const float*, const float* policy, int n, int, int ad, bool, int64_t,
              rl::Selection* out) override {
    ++calls;
    out->action.assign(policy, policy + n * ad);
    out->source.assign(static_cast<size_t>(n), replace ? rl::kSourceBayes : rl::kSourcePolicy);
    if (replace) out->action.assign(static_cast<size_t>(n * ad), 0.25f);
    out->u_model.assign(static_cast<size_t>(n), 0.5f);
    out->u_aleatoric.assign(static_cast<size_t>(n), 0.25f);
    out->u_reward.assign(static_cast<size_t>(n), 0.125f);
    return true;
  }
  int64_t degraded_steps() const override { return 0; }
  bool replace = false;
  int calls = 0;
};

// FixedSelector that also keeps what each call saw: the inputs and the policy's actions.
struct RecordingSelector : FixedSelector {
  bool Select(const float* inputs, const float* prev, const float* policy, int n, int in, int ad,
              bool evaluation, int64_t episode, rl::Selection* out) override {
    seen_inputs.insert(seen_inputs.end(), inputs, inputs + n * in);
    seen_policy.insert(seen_policy.end(), policy, policy + n * ad);
    return FixedSelector::Select(inputs, prev, policy, n, in, ad, evaluation, episode, out);
  }
  std::vector<float> seen_inputs, seen_policy;
};

TEST(TrainerTest, CriticGateExecutesTheBayesianActionOnlyWhereTheCriticPrefersIt) {
  PointMassEnv env({});
  Recorder rec;
  TrainerConfig config = SmallConfig();
  config.updates_per_step = 0.0;  // the critic stays as initialised, so Q can be recomputed
  config.critic_gate = "all";
  const int in = env.spec().obs_dim + env.spec().goal_dim, ad = env.spec().action_dim;
  auto sac = std::make_unique<Sac>(in, ad, SmallSac(), 3);
  Sac* critic = sac.get();
  Trainer trainer(config, env, std::move(sac), nullptr, &rec);
  RecordingSelector selector;
  selector.replace = true;
  trainer.set_action_selector(&selector);
  trainer.Train(3);
  const int n = env.spec().num_envs, steps = env.spec().max_steps;
  ASSERT_EQ(rec.data.size(), static_cast<size_t>(3 * n));
  const std::vector<float> bayes(static_cast<size_t>(ad), 0.25f);
  int kept = 0, overruled = 0;
  for (size_t e = 0; e < rec.data.size(); ++e) {
    const auto& d = rec.data[e];
    const size_t batch = e / static_cast<size_t>(n), i = e % static_cast<size_t>(n);
    for (int t = 0; t < steps; ++t) {
      const size_t row =
          (batch * static_cast<size_t>(steps) + static_cast<size_t>(t)) * static_cast<size_t>(n) +
          i;
      const float* x = &selector.seen_inputs[row * static_cast<size_t>(in)];
      const float* a_pi = &selector.seen_policy[row * static_cast<size_t>(ad)];
      float q_pi = 0, q_bayes = 0;
      critic->QValues(x, a_pi, 1, &q_pi);
      critic->QValues(x, bayes.data(), 1, &q_bayes);
      if (std::abs(q_bayes - q_pi) < 1e-4f) continue;  // too close to call across batchings
      const auto& executed = d.action[static_cast<size_t>(t)];
      if (q_bayes > q_pi) {
        EXPECT_EQ(d.source[static_cast<size_t>(t)], rl::kSourceBayes);
        EXPECT_EQ(executed[0], 0.25f);
        ++kept;
      } else {
        EXPECT_EQ(d.source[static_cast<size_t>(t)], rl::kSourcePolicy);
        EXPECT_EQ(executed[0], std::clamp(a_pi[0], -1.0f, 1.0f));
        ++overruled;
      }
    }
  }
  EXPECT_GT(kept, 0);
  EXPECT_GT(overruled, 0);
  EXPECT_GE(trainer.gated_steps(), overruled);  // plus the near-ties skipped here
}

TEST(TrainerTest, PassThroughSelectorIsBitIdenticalToNoSelector) {
  PointMassEnv env_a({}), env_b({});
  auto plain = MakeTrainer(env_a, nullptr);
  auto routed = MakeTrainer(env_b, nullptr);
  FixedSelector selector;
  routed->set_action_selector(&selector);
  plain->Train(6);
  routed->Train(6);
  EXPECT_GT(selector.calls, 0);
  EXPECT_EQ(plain->returns(), routed->returns());
}

TEST(TrainerTest, SelectedActionsAreExecutedAndRecordedWithUncertainties) {
  PointMassEnv env({});
  Recorder rec;
  auto trainer = MakeTrainer(env, &rec);
  FixedSelector selector;
  selector.replace = true;
  trainer->set_action_selector(&selector);
  trainer->Train(2);
  ASSERT_FALSE(rec.data.empty());
  for (const auto& d : rec.data) {
    for (int t = 0; t < d.num_steps; ++t) {
      EXPECT_EQ(d.action[static_cast<size_t>(t)][0], 0.25f);
      EXPECT_EQ(d.source[static_cast<size_t>(t)], rl::kSourceBayes);
      EXPECT_EQ(d.u_model[static_cast<size_t>(t)], 0.5f);
    }
  }
  EXPECT_NEAR(rec.summaries[0].mean_u_model, 0.5, 1e-6);
  EXPECT_NEAR(rec.summaries[0].mean_u_reward, 0.125, 1e-6);
  EXPECT_NEAR(rec.summaries[0].bayes_action_fraction, 1.0, 1e-9);
}

// Marks every step Bayesian and returns the action it was asked about unchanged.
struct EchoSelector : FixedSelector {
  bool Select(const float* inputs, const float* prev, const float* policy, int n, int in, int ad,
              bool evaluation, int64_t episode, rl::Selection* out) override {
    FixedSelector::Select(inputs, prev, policy, n, in, ad, evaluation, episode, out);
    out->source.assign(static_cast<size_t>(n), rl::kSourceBayes);
    return true;
  }
};

std::unique_ptr<Trainer> SacTrainer(PointMassEnv& env, TrainerObserver* observer,
                                    const TrainerConfig& config, float random_eps) {
  const int in = env.spec().obs_dim + env.spec().goal_dim;
  SacConfig sac = SmallSac();
  sac.random_eps = random_eps;
  return std::make_unique<Trainer>(
      config, env, std::make_unique<Sac>(in, env.spec().action_dim, sac, 3), nullptr, observer);
}

// bayes_exploration: kept. The selector is asked about the policy's mean action mu; a Bayesian
// choice a gets the policy's own perturbation, a + (a_pi - mu). A selector that echoes mu
// therefore executes a_pi itself: the same actions (to rounding) and the same noise stream as
// the run without a selector. Uniform random actions run as drawn and are not Bayesian.
TEST(TrainerTest, KeptExplorationAddsThePolicysOwnNoiseToTheChosenAction) {
  PointMassEnv env_plain({}), env_kept({});
  Recorder plain_rec, kept_rec;
  TrainerConfig config = SmallConfig();
  config.updates_per_step = 0.0;
  auto plain = SacTrainer(env_plain, &plain_rec, config, 0.3f);
  config.bayes_exploration = "kept";
  auto kept = SacTrainer(env_kept, &kept_rec, config, 0.3f);
  EchoSelector echo;
  kept->set_action_selector(&echo);
  plain->Train(3);
  kept->Train(3);
  ASSERT_EQ(plain_rec.data.size(), kept_rec.data.size());
  int random = 0, bayes = 0;
  for (size_t e = 0; e < plain_rec.data.size(); ++e) {
    const auto& p = plain_rec.data[e];
    const auto& k = kept_rec.data[e];
    for (int t = 0; t < p.num_steps; ++t) {
      const auto ut = static_cast<size_t>(t);
      for (size_t j = 0; j < p.action[ut].size(); ++j) {
        EXPECT_NEAR(k.action[ut][j], p.action[ut][j], 1e-5f) << "episode " << e << " step " << t;
      }
      if (k.source[ut] == rl::kSourceBayes) {
        ++bayes;
      } else {
        ++random;  // only random actions stay the policy's
      }
    }
  }
  EXPECT_GT(bayes, 0);
  EXPECT_GT(random, 0);
  EXPECT_NEAR(static_cast<double>(random) / (random + bayes), 0.3, 0.06);
  // What the selector saw was the policy's mean action: the deterministic action of those states.
  EXPECT_EQ(plain->returns(), kept->returns());
}

// With every action random, kept exploration leaves the whole run as it is without a selector.
TEST(TrainerTest, KeptExplorationNeverReplacesRandomActions) {
  PointMassEnv env_plain({}), env_kept({});
  TrainerConfig config = SmallConfig();
  auto plain = SacTrainer(env_plain, nullptr, config, 1.0f);
  config.bayes_exploration = "kept";
  Recorder rec;
  auto kept = SacTrainer(env_kept, &rec, config, 1.0f);
  FixedSelector bayes;
  bayes.replace = true;
  kept->set_action_selector(&bayes);
  plain->Train(4);
  kept->Train(4);
  EXPECT_GT(bayes.calls, 0);
  EXPECT_EQ(plain->returns(), kept->returns());
  for (const auto& s : rec.summaries) EXPECT_EQ(s.bayes_action_fraction, 0.0);
}

// A selector whose U_model varies with the state (0.1 + |first input|), so that the bonus
// differs from step to step; it replaces every action with 0.25.
struct VaryingUncertaintySelector : FixedSelector {
  bool Select(const float* inputs, const float* prev, const float* policy, int n, int in, int ad,
              bool evaluation, int64_t episode, rl::Selection* out) override {
    FixedSelector::Select(inputs, prev, policy, n, in, ad, evaluation, episode, out);
    for (int i = 0; i < n; ++i) {
      out->u_model[static_cast<size_t>(i)] = 0.1f + std::fabs(inputs[i * in]);
    }
    return true;
  }
};

// bayes_exploration: policy. The selector is asked (its uncertainties are recorded) but the
// policy's action runs: the run is the one without a selector, with the uncertainties added.
TEST(TrainerTest, PolicyExplorationRunsThePolicyAndKeepsTheUncertainties) {
  PointMassEnv env_plain({}), env_policy({});
  auto plain = MakeTrainer(env_plain, nullptr);
  TrainerConfig config = SmallConfig();
  config.bayes_exploration = "policy";
  Recorder rec;
  auto routed = MakeTrainer(env_policy, &rec, config);
  FixedSelector selector;
  selector.replace = true;  // it would execute 0.25 everywhere
  routed->set_action_selector(&selector);
  plain->Train(4);
  routed->Train(4);
  EXPECT_GT(selector.calls, 0);
  EXPECT_EQ(plain->returns(), routed->returns());
  ASSERT_FALSE(rec.data.empty());
  for (const auto& d : rec.data) {
    for (int t = 0; t < d.num_steps; ++t) {
      EXPECT_EQ(d.source[static_cast<size_t>(t)], rl::kSourcePolicy);
      EXPECT_EQ(d.u_model[static_cast<size_t>(t)], 0.5f);
    }
  }
  for (const auto& s : rec.summaries) EXPECT_EQ(s.bayes_action_fraction, 0.0);
}

// bayes_bonus: the replayed rewards get the normalised U_model, so training changes; the bonus
// and its running mean are in the checkpoint, so a resumed run continues bit for bit.
TEST(TrainerTest, BayesBonusChangesTrainingAndResumesBitForBit) {
  const std::string path = ::testing::TempDir() + "/trainer_bonus.bnn";
  TrainerConfig config = SmallConfig();
  config.bayes_exploration = "policy";
  PointMassEnv env_none({}), env_a({}), env_b({});
  VaryingUncertaintySelector s_none, s_a, s_b;
  auto none = MakeTrainer(env_none, nullptr, config);
  none->set_action_selector(&s_none);
  config.bayes_bonus = 0.5;
  config.bayes_bonus_episodes = 40;
  auto a = MakeTrainer(env_a, nullptr, config);
  a->set_action_selector(&s_a);
  none->Train(8);
  a->Train(4);
  a->SaveCheckpoint(path);
  const auto tensors = nn::ReadTensorInfo(path);
  EXPECT_NE(nn::FindTensor(tensors, "replay.bonus"), nullptr);
  EXPECT_NE(nn::FindTensor(tensors, "bonus.u_stats"), nullptr);
  a->Train(4);
  EXPECT_NE(a->returns(), none->returns());  // the bonus moved the critic, so the policy
  auto b = MakeTrainer(env_b, nullptr, config);
  b->set_action_selector(&s_b);
  b->LoadCheckpoint(path);
  b->Train(4);
  EXPECT_EQ(b->returns(), a->returns());
  // A run without the bonus has neither entry.
  none->SaveCheckpoint(path);
  const auto plain_tensors = nn::ReadTensorInfo(path);
  EXPECT_EQ(nn::FindTensor(plain_tensors, "replay.bonus"), nullptr);
  EXPECT_EQ(nn::FindTensor(plain_tensors, "bonus.u_stats"), nullptr);
}

// bayes_eval: policy tests the policy alone: the selector is not asked in evaluation episodes.
TEST(TrainerTest, PolicyEvaluationDoesNotAskTheSelector) {
  for (const std::string mode : {"selector", "policy"}) {
    PointMassEnv env({});
    TrainerConfig config = SmallConfig();
    config.bayes_eval = mode;
    auto trainer = MakeTrainer(env, nullptr, config);
    FixedSelector selector;
    selector.replace = true;
    trainer->set_action_selector(&selector);
    trainer->Train(1);
    const int during_training = selector.calls;
    const evaluation_result_t r = trainer->Evaluate(4);
    if (mode == "policy") {
      EXPECT_EQ(selector.calls, during_training);
    } else {
      EXPECT_GT(selector.calls, during_training);
    }
    EXPECT_EQ(r.num_episodes, 4);
  }
}

// The summary's Q gap is the critic's Q(s, a_executed) - Q(s, a_pi), averaged over the
// Bayesian steps, recomputed here from what the selector saw.
TEST(TrainerTest, QGapDiagnosticIsTheCriticsValueOfTheExecutedBayesianAction) {
  PointMassEnv env({});
  Recorder rec;
  TrainerConfig config = SmallConfig();
  config.updates_per_step = 0.0;  // the critic stays as initialised
  const int in = env.spec().obs_dim + env.spec().goal_dim, ad = env.spec().action_dim;
  auto sac = std::make_unique<Sac>(in, ad, SmallSac(), 3);
  Sac* critic = sac.get();
  Trainer trainer(config, env, std::move(sac), nullptr, &rec);
  RecordingSelector selector;
  selector.replace = true;
  trainer.set_action_selector(&selector);
  trainer.Train(2);
  const int n = env.spec().num_envs, steps = env.spec().max_steps;
  const std::vector<float> bayes(static_cast<size_t>(ad), 0.25f);
  ASSERT_EQ(rec.summaries.size(), static_cast<size_t>(2 * n));
  for (size_t e = 0; e < rec.summaries.size(); ++e) {
    const size_t batch = e / static_cast<size_t>(n), i = e % static_cast<size_t>(n);
    double gap = 0.0;
    for (int t = 0; t < steps; ++t) {
      const size_t row =
          (batch * static_cast<size_t>(steps) + static_cast<size_t>(t)) * static_cast<size_t>(n) +
          i;
      float q_pi = 0, q_bayes = 0;
      critic->QValues(&selector.seen_inputs[row * static_cast<size_t>(in)],
                      &selector.seen_policy[row * static_cast<size_t>(ad)], 1, &q_pi);
      critic->QValues(&selector.seen_inputs[row * static_cast<size_t>(in)], bayes.data(), 1,
                      &q_bayes);
      gap += (double{q_bayes} - q_pi) / steps;
    }
    EXPECT_NEAR(rec.summaries[e].bayes_q_gap, gap, 1e-4);
    EXPECT_EQ(rec.summaries[e].bayes_replaced_random, 0.0);  // SmallSac has no random actions
  }
}

TEST(AgentOptionsTest, UnknownKeysAndBadValuesAreNamed) {
  AgentOptions options;
  ConfigSchema schema = MakeAgentSchema(&options);
  FlatConfig flat;
  ApplyOverride("sac.gamma=0.95", &flat);
  ApplyOverride("episodes = 42", &flat);
  ApplyOverride("sac.hidden=[32, 16]", &flat);
  schema.Apply(flat);
  EXPECT_FLOAT_EQ(options.sac.gamma, 0.95f);
  EXPECT_EQ(options.trainer.episodes, 42);
  EXPECT_EQ(options.sac.hidden, (std::vector<int>{32, 16}));
  const auto message = [&](const std::string& assignment) {
    FlatConfig f;
    ApplyOverride(assignment, &f);
    try {
      schema.Apply(f);
      ValidateAgentOptions(options);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message("sac.gama=1").find("'sac.gama'"), std::string::npos);
  EXPECT_NE(message("episodes=ten").find("'episodes'"), std::string::npos);
  EXPECT_NE(message("her=maybe").find("'her'"), std::string::npos);
  EXPECT_NE(message("sac.hidden=[0]").find("'sac.hidden'"), std::string::npos);
  EXPECT_NE(message("algorithm=a2c").find("'algorithm'"), std::string::npos);
  EXPECT_THROW(ApplyOverride("novalue", &flat), ConfigError);
}

// The ConfigError message of applying and validating `assignments`; empty when they are valid.
std::string ValidationMessage(const std::vector<std::string>& assignments) {
  AgentOptions options;
  FlatConfig f;
  for (const std::string& a : assignments) ApplyOverride(a, &f);
  try {
    MakeAgentSchema(&options).Apply(f);
    ValidateAgentOptions(options);
  } catch (const ConfigError& e) {
    return std::string(e.what());
  }
  return std::string();
}

TEST(AgentOptionsTest, BayesBonusNeedsBayesAnOffPolicyAlgorithmAndAWeightInZeroOne) {
  EXPECT_EQ(ValidationMessage({"bayes=true", "bayes_bonus=0.3", "bayes_exploration=policy"}), "");
  EXPECT_NE(ValidationMessage({"bayes_bonus=0.3"}).find("'bayes_bonus'"), std::string::npos);
  EXPECT_NE(ValidationMessage({"bayes=true", "bayes_bonus=1.5"}).find("'bayes_bonus'"),
            std::string::npos);
  EXPECT_NE(ValidationMessage({"bayes=true", "bayes_bonus=-0.1"}).find("'bayes_bonus'"),
            std::string::npos);
  EXPECT_NE(
      ValidationMessage({"bayes=true", "algorithm=ppo", "bayes_bonus=0.3"}).find("'bayes_bonus'"),
      std::string::npos);
  EXPECT_NE(ValidationMessage({"bayes=true", "bayes_bonus=0.3", "bayes_bonus_episodes=0"})
                .find("'bayes_bonus_episodes'"),
            std::string::npos);
  EXPECT_NE(ValidationMessage({"bayes_exploration=sometimes"}).find("'bayes_exploration'"),
            std::string::npos);
  EXPECT_EQ(ValidationMessage({"algorithm=ppo", "bayes_exploration=policy"}), "");
}

TEST(AgentOptionsTest, GraspStartNeedsPickAndPlaceAndAShare) {
  EXPECT_EQ(ValidationMessage({"task=FetchPickAndPlace", "grasp_start=0.5"}), "");
  EXPECT_EQ(ValidationMessage({"task=pick_and_place", "grasp_start=1"}), "");
  EXPECT_EQ(ValidationMessage({"task=FetchPush", "grasp_start=0"}), "");
  EXPECT_NE(ValidationMessage({"task=FetchPush", "grasp_start=0.5"}).find("'grasp_start'"),
            std::string::npos);
  EXPECT_NE(ValidationMessage({"task=FetchPickAndPlace", "grasp_start=1.5"}).find("'grasp_start'"),
            std::string::npos);
  EXPECT_NE(ValidationMessage({"task=FetchPickAndPlace", "grasp_start=-0.1"}).find("'grasp_start'"),
            std::string::npos);
}

TEST(AgentOptionsTest, TqcKeysAreValidated) {
  EXPECT_EQ(ValidationMessage({"sac.quantiles=25", "sac.drop_per_net=2"}), "");
  EXPECT_EQ(ValidationMessage({"sac.drop_per_net=30"}), "");  // unused without quantiles
  EXPECT_NE(ValidationMessage({"sac.quantiles=-1"}).find("'sac.quantiles'"), std::string::npos);
  EXPECT_NE(
      ValidationMessage({"sac.quantiles=25", "sac.drop_per_net=25"}).find("'sac.drop_per_net'"),
      std::string::npos);
  EXPECT_NE(
      ValidationMessage({"sac.quantiles=25", "sac.drop_per_net=-1"}).find("'sac.drop_per_net'"),
      std::string::npos);
}

TEST(AgentOptionsTest, EffectiveConfigRoundTripsThroughYaml) {
  AgentOptions options;
  ConfigSchema schema = MakeAgentSchema(&options);
  options.sac.tau = 0.125f;
  options.task = "FetchPush";
  const std::string path = ::testing::TempDir() + "/effective.yaml";
  std::ofstream(path) << schema.ToYaml();
  AgentOptions back;
  ConfigSchema back_schema = MakeAgentSchema(&back);
  back_schema.Apply(LoadConfigFile(path));
  EXPECT_EQ(back.task, "FetchPush");
  EXPECT_FLOAT_EQ(back.sac.tau, 0.125f);
  EXPECT_EQ(back_schema.ToYaml(), schema.ToYaml());
}

TEST(AgentOptionsTest, IncludeLoadsTheBaseFirstAndNamesCyclesAndMissingFiles) {
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / ("include_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir / "sub");
  std::ofstream(dir / "base.yaml") << "episodes: 10\nbatch_size: 64\nsac:\n  tau: 0.5\n";
  std::ofstream(dir / "sub" / "mid.yaml") << "include: ../base.yaml\nbatch_size: 128\n";
  std::ofstream(dir / "top.yaml") << "include: [sub/mid.yaml]\nsac:\n  tau: 0.25\n";
  const FlatConfig flat = LoadConfigFile((dir / "top.yaml").string());
  EXPECT_EQ(flat.at("episodes"), "10");     // from base, two levels down
  EXPECT_EQ(flat.at("batch_size"), "128");  // mid replaces base
  EXPECT_EQ(flat.at("sac.tau"), "0.25");    // top replaces both
  EXPECT_EQ(flat.count("include"), 0u);
  const auto message = [](const std::filesystem::path& path) {
    try {
      LoadConfigFile(path.string());
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  std::ofstream(dir / "a.yaml") << "include: b.yaml\n";
  std::ofstream(dir / "b.yaml") << "include: a.yaml\n";
  EXPECT_NE(message(dir / "a.yaml").find("include cycle"), std::string::npos);
  std::ofstream(dir / "lost.yaml") << "include: nowhere.yaml\n";
  EXPECT_NE(message(dir / "lost.yaml").find("'nowhere.yaml' not found"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(AgentOptionsTest, ShippedConfigsParse) {
  for (const auto& entry : std::filesystem::directory_iterator(BDRL_SOURCE_DIR "/configs")) {
    if (entry.path().extension() != ".yaml") continue;
    AgentOptions options;
    ConfigSchema schema = MakeAgentSchema(&options);
    EXPECT_NO_THROW(schema.Apply(LoadConfigFile(entry.path().string()))) << entry.path();
    EXPECT_NO_THROW(ValidateAgentOptions(options)) << entry.path();
  }
}

}  // namespace
}  // namespace bdrl::agent
