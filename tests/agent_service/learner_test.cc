// The learners behind the Trainer: MakeLearner picks the one config.algorithm needs; the
// demonstrations go to the replay of either (PPO's holds nothing else); PPO trains on its
// rollouts reproducibly, and evaluating in between does not touch them.
#include "agent_service/learner.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace bdrl::agent
