// The learners behind the Trainer: MakeLearner picks the one config.algorithm needs; the
// off-policy learner keeps demonstrations in its replay; PPO's trains on its rollouts
// reproducibly, keeps an empty replay and refuses demonstrations.
#include "agent_service/learner.h"

#include <gtest/gtest.h>

#include <memory>
#include <stdexcept>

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

TEST(LearnerTest, OffPolicyDemonstrationsGoToTheReplay) {
  PointMassEnv env({});
  TrainerConfig config;
  config.episodes = 4;
  Trainer trainer(config, env, SmallSac(env), nullptr, nullptr);
  const int steps = env.spec().max_steps, od = env.spec().obs_dim, gd = env.spec().goal_dim;
  Episode e;
  e.num_steps = steps;
  e.obs.assign(static_cast<size_t>((steps + 1) * od), 0.1f);
  e.achieved.assign(static_cast<size_t>((steps + 1) * gd), 0.1f);
  e.goal.assign(static_cast<size_t>(gd), 0.5f);
  e.action.assign(static_cast<size_t>(steps * env.spec().action_dim), 0.0f);
  auto learner = MakeLearner(config, env, SmallSac(env), nullptr);
  ObservationNormalizer obs_norm(od), goal_norm(gd);
  std::mt19937_64 rng(1);
  int64_t updates = 0;
  double seconds = 0.0;
  LearnerContext context{obs_norm, goal_norm, rng, updates, seconds};
  learner->AddDemonstration(e, context);
  EXPECT_EQ(learner->replay().num_episodes(), 1);
  EXPECT_EQ(updates, 0);
  trainer.AddDemonstration(e);
  trainer.Train();
  EXPECT_EQ(trainer.episodes_done(), 4);
}

TEST(LearnerTest, PpoTrainsReproduciblyWithAnEmptyReplay) {
  PointMassEnv env_a({}), env_b({});
  Trainer a(PpoConfigFor(8), env_a, nullptr, SmallPpo(env_a), nullptr);
  Trainer b(PpoConfigFor(8), env_b, nullptr, SmallPpo(env_b), nullptr);
  a.Train();
  b.Train();
  ASSERT_EQ(a.returns().size(), 8u);
  EXPECT_EQ(a.returns(), b.returns());
  EXPECT_EQ(a.env_steps(), 8 * env_a.spec().max_steps);
  Episode e;
  EXPECT_THROW(a.AddDemonstration(e), std::logic_error);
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
