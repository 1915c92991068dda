// The learners behind the Trainer: MakeLearner picks the one config.algorithm needs; the
// demonstrations go to the replay of either (PPO's holds nothing else); PPO trains on its
// rollouts reproducibly, and evaluating in between does not touch them.
#include "agent_service/learner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <stdexcept>
#include <vector>

#include "agent_service/algorithms/ppo.h"
#include "agent_service/algorithms/sac.h"
#include "agent_service/point_mass_env.h"
#include "agent_service/trainer.h"

namespace bdrl::agent {
namespace {

constexpr uint64_t kSeed = 4;

std::unique_ptr<Sac> SmallSac(const VectorEnv& env) {
  SacConfig c;
  c.hidden = {16, 16};
  return std::make_unique<Sac>(env.spec().obs_dim + env.spec().goal_dim, env.spec().action_dim, c,
                               kSeed);
}

std::unique_ptr<Ppo> SmallPpo(const VectorEnv& env) {
  PpoConfig c;
  c.hidden = {16, 16};
  return std::make_unique<Ppo>(env.spec().obs_dim + env.spec().goal_dim, env.spec().action_dim, c,
                               kSeed);
}

TrainerConfig PpoConfigFor(int episodes) {
  TrainerConfig c;
  c.algorithm = "ppo";
  c.seed = 3;
  c.episodes = episodes;
  return c;
}

TEST(LearnerTest, MakeLearnerNeedsTheAlgorithmTheNameAsksFor) {
  PointMassEnv env({});
  TrainerConfig sac;
  EXPECT_THROW(MakeLearner(sac, env, nullptr, SmallPpo(env)), std::invalid_argument);
  EXPECT_THROW(MakeLearner(PpoConfigFor(4), env, SmallSac(env), nullptr), std::invalid_argument);
  EXPECT_THROW(MakeLearner(sac, env, SmallSac(env), SmallPpo(env)), std::invalid_argument);
  EXPECT_THROW(MakeLearner(sac, env, nullptr, nullptr), std::invalid_argument);
  // Off-policy: a critic for the critic check; PPO: none.
  EXPECT_NE(MakeLearner(sac, env, SmallSac(env), nullptr)->critic(), nullptr);
  EXPECT_EQ(MakeLearner(PpoConfigFor(4), env, nullptr, SmallPpo(env))->critic(), nullptr);
}

// A still point at 0.1 with the goal at 0.5.
rl::Episode StillEpisode(const VectorEnvSpec& spec) {
  const int steps = spec.max_steps;
  rl::Episode e;
  e.num_steps = steps;
  e.obs.assign(static_cast<size_t>((steps + 1) * spec.obs_dim), 0.1f);
  e.achieved.assign(static_cast<size_t>((steps + 1) * spec.goal_dim), 0.1f);
  e.goal.assign(static_cast<size_t>(spec.goal_dim), 0.5f);
  e.action.assign(static_cast<size_t>(steps * spec.action_dim), 0.0f);
  return e;
}

TEST(LearnerTest, DemonstrationsGoToTheReplayAndMoveTheNormalisers) {
  PointMassEnv env({});
  const int od = env.spec().obs_dim, gd = env.spec().goal_dim;
  for (const bool ppo : {false, true}) {
    const TrainerConfig config = ppo ? PpoConfigFor(4) : TrainerConfig{};
    auto learner = ppo ? MakeLearner(config, env, nullptr, SmallPpo(env))
                       : MakeLearner(config, env, SmallSac(env), nullptr);
    rl::ObservationNormalizer obs_norm(od), goal_norm(gd);
    std::mt19937_64 rng(1);
    int64_t updates = 0;
    double seconds = 0.0;
    LearnerContext context{obs_norm, goal_norm, rng, updates, seconds};
    EXPECT_EQ(learner->replay().num_episodes(), 0);
    learner->AddDemonstration(StillEpisode(env.spec()), context);
    EXPECT_EQ(learner->replay().num_episodes(), 1) << ppo;
    EXPECT_EQ(updates, 0);
    // Every relabelled observation is 0.1: the normalised observation becomes 0.
    const std::vector<float> obs(static_cast<size_t>(od), 0.1f);
    std::vector<float> out(static_cast<size_t>(od), 1.0f);
    obs_norm.Normalize(obs.data(), 1, out.data());
    EXPECT_NEAR(out[0], 0.0f, 1e-3f) << ppo;
  }
}

TEST(LearnerTest, TrainerDemonstrationsThenTraining) {
  PointMassEnv env({});
  TrainerConfig config;
  config.episodes = 4;
  Trainer trainer(config, env, SmallSac(env), nullptr, nullptr);
  trainer.AddDemonstration(StillEpisode(env.spec()));
  trainer.Train();
  EXPECT_EQ(trainer.episodes_done(), 4);
}

TEST(LearnerTest, PpoTrainsReproducibly) {
  PointMassEnv env_a({}), env_b({});
  Trainer a(PpoConfigFor(8), env_a, nullptr, SmallPpo(env_a), nullptr);
  Trainer b(PpoConfigFor(8), env_b, nullptr, SmallPpo(env_b), nullptr);
  a.Train();
  b.Train();
  ASSERT_EQ(a.returns().size(), 8u);
  EXPECT_EQ(a.returns(), b.returns());
  EXPECT_EQ(a.env_steps(), 8 * env_a.spec().max_steps);
}

TEST(LearnerTest, PpoEvaluationLeavesTheTrainingRolloutAlone) {
  // Evaluating between training batches must not change what PPO learns from.
  PointMassEnv env_a({}), env_b({});
  TrainerConfig with_eval = PpoConfigFor(8);
  with_eval.random_episodes = 4;  // the first batches' rows come from Act being skipped
  TrainerConfig without = with_eval;
  with_eval.eval_every = 2;
  with_eval.eval_episodes = 2;
  Trainer a(with_eval, env_a, nullptr, SmallPpo(env_a), nullptr);
  Trainer b(without, env_b, nullptr, SmallPpo(env_b), nullptr);
  a.Train();
  b.Train();
  EXPECT_EQ(a.returns(), b.returns());
}

// An on-policy algorithm that acts with zeros and keeps every rollout it is asked to learn.
struct RolloutRecorder : OnPolicyAlgorithm {
  explicit RolloutRecorder(int rollout) : batches(rollout) {}
  std::string name() const override { return "ppo"; }
  void Act(const float*, int n, bool, float* actions, float* log_probs, float* values) override {
    std::fill_n(actions, n * 2, 0.0f);
    std::fill_n(log_probs, n, -1.0f);
    std::fill_n(values, n, 0.5f);
  }
  void Evaluate(const float*, const float*, int n, float* log_probs, float* values) override {
    std::fill_n(log_probs, n, -1.0f);
    for (int i = 0; i < n; ++i) values[i] = static_cast<float>(++evaluations);
  }
  void Update(const Rollout& r) override { rollouts.push_back(r); }
  TrainStats stats() const override { return {}; }
  std::vector<nn::NamedTensor> State() override { return {}; }
  nn::Rng& rng() override { return rng_; }
  int rollout_batches() const override { return batches; }
  int batches, evaluations = 0;
  std::vector<Rollout> rollouts;
  nn::Rng rng_{1};
};

struct DataRecorder : TrainerObserver {
  void OnEpisode(const episode_summary_t&, const episode_data_t* d) override {
    if (d) data.push_back(*d);
  }
  void OnTrainStats(const training_stats_t&) override {}
  void OnEvaluation(const evaluation_result_t&) override {}
  std::vector<episode_data_t> data;
};

// ppo.rollout_batches = 2: one update per two episode batches, on a rollout that holds batch k's
// env i as env k n + i (its rewards, and its own bootstrap value V(s_T)).
TEST(LearnerTest, PpoRolloutOfTwoBatchesHoldsBothAsEnvs) {
  PointMassEnv env({});
  ASSERT_EQ(env.spec().action_dim, 2);
  const int n = env.spec().num_envs, steps = env.spec().max_steps;
  auto algo = std::make_unique<RolloutRecorder>(2);
  RolloutRecorder* rec = algo.get();
  DataRecorder data;
  Trainer trainer(PpoConfigFor(4 * n), env, nullptr, std::move(algo), &data);
  trainer.Train();
  ASSERT_EQ(rec->rollouts.size(), 2u);  // 4 batches
  ASSERT_EQ(data.data.size(), static_cast<size_t>(4 * n));
  for (size_t u = 0; u < 2; ++u) {
    const Rollout& r = rec->rollouts[u];
    EXPECT_EQ(r.num_envs, 2 * n);
    EXPECT_EQ(r.num_steps, steps);
    ASSERT_EQ(r.rewards.size(), static_cast<size_t>(2 * n * steps));
    for (int k = 0; k < 2; ++k) {
      for (int i = 0; i < n; ++i) {
        const auto& d = data.data[(2 * u + static_cast<size_t>(k)) * static_cast<size_t>(n) +
                                  static_cast<size_t>(i)];
        for (int t = 0; t < steps; ++t) {
          EXPECT_EQ(r.rewards[static_cast<size_t>(t * 2 * n + k * n + i)],
                    d.reward[static_cast<size_t>(t)]);
        }
        // Evaluate numbers its rows: batch k's env i got value (batch index) * n + i + 1.
        EXPECT_EQ(r.last_values[static_cast<size_t>(k * n + i)],
                  static_cast<float>((2 * static_cast<int>(u) + k) * n + i + 1));
      }
    }
  }
}

// random_episodes does not apply to PPO: its rollouts need the policy's own samples.
TEST(LearnerTest, PpoIgnoresRandomEpisodes) {
  PointMassEnv env_a({}), env_b({});
  TrainerConfig with_random = PpoConfigFor(8), without = PpoConfigFor(8);
  with_random.random_episodes = 4;
  Trainer a(with_random, env_a, nullptr, SmallPpo(env_a), nullptr);
  Trainer b(without, env_b, nullptr, SmallPpo(env_b), nullptr);
  a.Train();
  b.Train();
  EXPECT_EQ(a.returns(), b.returns());
}

}  // namespace
}  // namespace bdrl::agent

namespace bdrl::agent {
namespace {

// The real Ppo behind a check of every rollout it is given, before its update.
struct CheckedPpo : OnPolicyAlgorithm {
  explicit CheckedPpo(std::unique_ptr<Ppo> ppo) : inner(std::move(ppo)) {}
  std::string name() const override { return inner->name(); }
  void Act(const float* inputs, int n, bool explore, float* actions, float* log_probs,
           float* values) override {
    inner->Act(inputs, n, explore, actions, log_probs, values);
  }
  void Evaluate(const float* inputs, const float* actions, int n, float* log_probs,
                float* values) override {
    inner->Evaluate(inputs, actions, n, log_probs, values);
  }
  void Update(const Rollout& r) override {
    // The policy has not changed since the rollout was collected: every row's stored log-prob
    // must be log pi(a|s) of the action the rollout holds for it, foreign or sampled.
    const size_t rows = static_cast<size_t>(r.num_steps * r.num_envs);
    recomputed.resize(rows);
    std::vector<float> values(rows);
    inner->Evaluate(r.inputs.data(), r.actions.data(), static_cast<int>(rows), recomputed.data(),
                    values.data());
    rollouts.push_back(r);
    inner->Update(r);
  }
  TrainStats stats() const override { return inner->stats(); }
  std::vector<nn::NamedTensor> State() override { return inner->State(); }
  nn::Rng& rng() override { return inner->rng(); }
  std::unique_ptr<Ppo> inner;
  std::vector<Rollout> rollouts;
  std::vector<float> recomputed;  // of the last rollout
};

// Replaces env 0's action with a fixed one (Bayesian) at every training step; env 1 keeps the
// policy's.
struct FirstEnvSelector : rl::ActionSelector {
  bool Select(const float*, const float*, const float* policy, int n, int, int ad, bool, int64_t,
              rl::Selection* out) override {
    out->action.assign(policy, policy + n * ad);
    out->source.assign(static_cast<size_t>(n), rl::kSourcePolicy);
    for (int k = 0; k < ad; ++k) out->action[static_cast<size_t>(k)] = kAction[k];
    out->source[0] = rl::kSourceBayes;
    out->u_model.assign(static_cast<size_t>(n), 0.0f);
    out->u_aleatoric = out->u_reward = out->u_model;
    return true;
  }
  int64_t degraded_steps() const override { return 0; }
  static constexpr float kAction[2] = {0.75f, -0.5f};
};

// PPO through the real Trainer with a selector: the Bayesian rows of the rollout hold the
// executed action, the foreign flag and the current policy's log-density of that action
// (re-evaluated when it replaced the sample); the policy's own rows keep their sample and its
// log-prob. The update then runs on it.
TEST(LearnerTest, PpoRolloutReEvaluatesTheLogProbOfSelectedActions) {
  PointMassEnv env({});
  const int n = env.spec().num_envs, steps = env.spec().max_steps;
  ASSERT_EQ(n, 2);
  auto algo = std::make_unique<CheckedPpo>(SmallPpo(env));
  CheckedPpo* ppo = algo.get();
  TrainerConfig config = PpoConfigFor(2 * n);
  config.bayes = true;
  Trainer trainer(config, env, nullptr, std::move(algo), nullptr);
  FirstEnvSelector selector;
  trainer.set_action_selector(&selector);
  trainer.Train();
  ASSERT_EQ(ppo->rollouts.size(), 2u);
  EXPECT_GT(ppo->stats().updates, 0);
  const Rollout& r = ppo->rollouts.back();
  ASSERT_EQ(r.foreign.size(), static_cast<size_t>(steps * n));
  int differs = 0;
  for (int t = 0; t < steps; ++t) {
    for (int i = 0; i < n; ++i) {
      const size_t row = static_cast<size_t>(t * n + i);
      const float* a = &r.actions[row * 2];
      EXPECT_NEAR(r.log_probs[row], ppo->recomputed[row], 1e-4f) << "t " << t << " env " << i;
      if (i == 0) {
        EXPECT_EQ(r.foreign[row], 1) << "t " << t;
        EXPECT_EQ(a[0], FirstEnvSelector::kAction[0]);
        EXPECT_EQ(a[1], FirstEnvSelector::kAction[1]);
      } else {
        EXPECT_EQ(r.foreign[row], 0) << "t " << t;
        differs += a[0] != FirstEnvSelector::kAction[0] ? 1 : 0;
      }
    }
  }
  EXPECT_EQ(differs, steps) << "env 1 ran the policy's samples";
}

}  // namespace
}  // namespace bdrl::agent
