// FetchEnv contract (docs/tasks.md): task table, observation layout, reward and success,
// object and goal sampling, determinism, errors, mat2euler.
#include "sim_service/fetch_env.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include "rl/task_dims.h"

namespace bdrl::sim {
namespace {

using Action = std::array<double, kActionDim>;

constexpr TaskId kAllTasks[] = {TaskId::kReach, TaskId::kPush, TaskId::kPickAndPlace,
                                TaskId::kSlide};
constexpr TaskId kObjectTasks[] = {TaskId::kPush, TaskId::kPickAndPlace, TaskId::kSlide};
constexpr double kDt = 0.04;

bool SameBits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

bool SameBits(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::memcmp(a.data(), b.data(), sizeof(a)) == 0;
}

// Deterministic pseudo-random actions, slightly beyond the bounds to exercise clipping.
std::vector<Action> RandomActions(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  std::vector<Action> actions(n);
  for (Action& a : actions) {
    for (double& x : a) x = u(rng);
  }
  return actions;
}

TEST(FetchTaskTest, ParseTaskAcceptsTheDocumentedSpellings) {
  EXPECT_EQ(ParseTask("FetchReach"), TaskId::kReach);
  EXPECT_EQ(ParseTask("Reach"), TaskId::kReach);
  EXPECT_EQ(ParseTask("reach"), TaskId::kReach);
  EXPECT_EQ(ParseTask("FetchPush"), TaskId::kPush);
  EXPECT_EQ(ParseTask("FetchPickAndPlace"), TaskId::kPickAndPlace);
  EXPECT_EQ(ParseTask("pick_and_place"), TaskId::kPickAndPlace);
  EXPECT_EQ(ParseTask("slide"), TaskId::kSlide);
  EXPECT_FALSE(ParseTask("FetchDance").has_value());
  EXPECT_FALSE(ParseTask("").has_value());
}

TEST(FetchTaskTest, TaskTableMatchesSpecSection1) {
  const TaskParams& slide = GetTaskParams(TaskId::kSlide);
  EXPECT_DOUBLE_EQ(slide.gripper_extra_height, -0.02);
  EXPECT_DOUBLE_EQ(slide.target_offset[0], 0.4);
  EXPECT_DOUBLE_EQ(slide.obj_range, 0.1);
  EXPECT_DOUBLE_EQ(slide.target_range, 0.3);
  EXPECT_FALSE(GetTaskParams(TaskId::kPickAndPlace).block_gripper);
  EXPECT_TRUE(GetTaskParams(TaskId::kPickAndPlace).target_in_the_air);
  EXPECT_FALSE(GetTaskParams(TaskId::kPush).target_in_the_air);
  EXPECT_FALSE(GetTaskParams(TaskId::kReach).has_object);
  for (TaskId task : kAllTasks) {
    EXPECT_EQ(GetTaskParams(task).id, task);
  }
}

// The agent and bdrl-uncertainty size their networks and replays from rl/task_dims.h.
TEST(FetchTaskTest, LearnerTaskSizesMatchTheEnv) {
  for (TaskId task : kAllTasks) {
    const TaskParams& p = GetTaskParams(task);
    const rl::TaskDims* dims = rl::FindTaskDims(p.name);
    ASSERT_NE(dims, nullptr) << p.name;
    FetchEnv env(task);
    env.Reset(3);
    EXPECT_EQ(dims->obs_dim, env.observation_dim()) << p.name;
    EXPECT_EQ(dims->obs_dim, static_cast<int>(env.observation().size())) << p.name;
    EXPECT_EQ(dims->goal_dim, kGoalDim);
    EXPECT_EQ(dims->action_dim, kActionDim);
    EXPECT_EQ(dims->max_steps, kMaxEpisodeSteps);
  }
  EXPECT_EQ(std::size(rl::kFetchTaskDims), std::size(kAllTasks));
}

TEST(FetchEnvTest, MissingModelThrowsWithPath) {
  try {
    FetchEnv env(TaskId::kReach, "/nonexistent/models");
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/models/reach/task.xml"), std::string::npos);
  }
}

// ---------------------------------------------------------------------------------------------
// Reward and success
// ---------------------------------------------------------------------------------------------

TEST(FetchRewardTest, SparseRewardAndSuccessAtTheThreshold) {
  const double origin[3] = {0.0, 0.0, 0.0};
  const double inside[3] = {0.0, 0.0, 0.0499};
  const double outside[3] = {0.03, 0.0, 0.0401};  // distance 0.0501
  const double exact[3] = {0.0, 0.0, 0.05};
  ASSERT_EQ(std::sqrt(0.05 * 0.05), 0.05);  // so `exact` is exactly at the threshold
  EXPECT_EQ(ComputeReward(origin, inside), 0.0);
  EXPECT_TRUE(IsSuccess(origin, inside));
  EXPECT_EQ(ComputeReward(origin, outside), -1.0);
  EXPECT_FALSE(IsSuccess(origin, outside));
  EXPECT_EQ(ComputeReward(origin, exact), 0.0);  // not > 0.05 ...
  EXPECT_FALSE(IsSuccess(origin, exact));        // ... and not < 0.05
}

TEST(FetchRewardTest, BatchRewardEqualsSingle) {
  constexpr int kN = 257;
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-0.06, 0.06);
  std::vector<double> achieved(kGoalDim * kN), desired(kGoalDim * kN), rewards(kN, 99.0);
  for (double& x : achieved) x = u(rng);
  for (double& x : desired) x = u(rng);
  ComputeReward(achieved.data(), desired.data(), kN, rewards.data());
  int zeros = 0;
  for (int i = 0; i < kN; ++i) {
    EXPECT_EQ(rewards[i], ComputeReward(&achieved[kGoalDim * i], &desired[kGoalDim * i]));
    zeros += rewards[i] == 0.0 ? 1 : 0;
  }
  EXPECT_GT(zeros, 0);  // both outcomes occur in the batch
  EXPECT_LT(zeros, kN);
}

// ---------------------------------------------------------------------------------------------
// Errors and episode bookkeeping
// ---------------------------------------------------------------------------------------------

TEST(FetchEnvTest, StepBeforeResetThrowsLogicError) {
  FetchEnv env(TaskId::kReach);
  EXPECT_FALSE(env.has_reset());
  const Action a{};
  EXPECT_THROW(env.Step(a.data()), std::logic_error);
}

TEST(FetchEnvTest, NonFiniteActionThrowsInvalidArgument) {
  FetchEnv env(TaskId::kPush);
  env.Reset(1);
  Action a{0.1, 0.0, 0.0, 0.0};
  a[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(env.Step(a.data()), std::invalid_argument);
  a[2] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(env.Step(a.data()), std::invalid_argument);
  EXPECT_EQ(env.elapsed_steps(), 0);
}

TEST(FetchEnvTest, TruncatesAfterFiftySteps) {
  FetchEnv env(TaskId::kReach);
  env.Reset(1);
  const Action a{};
  for (int s = 1; s < kMaxEpisodeSteps; ++s) EXPECT_FALSE(env.Step(a.data()).truncated);
  EXPECT_TRUE(env.Step(a.data()).truncated);
  EXPECT_EQ(env.elapsed_steps(), kMaxEpisodeSteps);
  EXPECT_NEAR(env.sim_time(), 0.4 + kMaxEpisodeSteps * kDt, 1e-9);
  env.Reset(2);
  EXPECT_EQ(env.elapsed_steps(), 0);
}

TEST(FetchEnvTest, StepRewardMatchesComputeReward) {
  FetchEnv env(TaskId::kReach);
  env.Reset(9);
  for (const Action& a : RandomActions(20, 9)) {
    const StepResult r = env.Step(a.data());
    EXPECT_EQ(r.reward, ComputeReward(env.achieved_goal().data(), env.desired_goal().data()));
    EXPECT_EQ(r.success, IsSuccess(env.achieved_goal().data(), env.desired_goal().data()));
  }
}

// ---------------------------------------------------------------------------------------------
// Observation layout
// ---------------------------------------------------------------------------------------------

TEST(FetchObservationTest, LayoutMatchesSpecTable) {
  for (TaskId task : kAllTasks) {
    FetchEnv env(task);
    env.Reset(21);
    for (const Action& a : RandomActions(6, 21)) env.Step(a.data());
    const std::vector<double>& obs = env.observation();
    const mjModel* m = env.model();
    const mjData* d = env.data();
    const bool object = env.params().has_object;
    ASSERT_EQ(env.observation_dim(), object ? 25 : 10);
    ASSERT_EQ(static_cast<int>(obs.size()), env.observation_dim());
    const int grip = mj_name2id(m, mjOBJ_SITE, "robot0:grip");
    for (int i = 0; i < 3; ++i) EXPECT_EQ(obs[i], d->site_xpos[3 * grip + i]);
    const int state = object ? 9 : 3;  // gripper_state (r, l)
    EXPECT_EQ(obs[state], env.finger_qpos()[0]);
    EXPECT_EQ(obs[state + 1], env.finger_qpos()[1]);
    const int r_dof = m->jnt_dofadr[mj_name2id(m, mjOBJ_JOINT, "robot0:r_gripper_finger_joint")];
    const int l_dof = m->jnt_dofadr[mj_name2id(m, mjOBJ_JOINT, "robot0:l_gripper_finger_joint")];
    EXPECT_DOUBLE_EQ(obs[object ? 23 : 8], d->qvel[r_dof] * kDt);
    EXPECT_DOUBLE_EQ(obs[object ? 24 : 9], d->qvel[l_dof] * kDt);
    // Velocities are site velocities x dt; mj_objectVelocity gives (angular, linear).
    double grip_vel[6];
    mj_objectVelocity(m, d, mjOBJ_SITE, grip, grip_vel, 0);
    const int velp = object ? 20 : 5;
    if (env.params().block_gripper) {  // after mj_forward, cvel matches qvel
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(obs[velp + i], grip_vel[3 + i] * kDt, 1e-9);
    }
    if (!object) {
      for (int i = 0; i < 3; ++i) EXPECT_EQ(env.achieved_goal()[i], obs[i]);
      continue;
    }
    const int site = mj_name2id(m, mjOBJ_SITE, "object0");
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(obs[3 + i], d->site_xpos[3 * site + i]);
      EXPECT_EQ(env.achieved_goal()[i], obs[3 + i]);
      EXPECT_DOUBLE_EQ(obs[6 + i], obs[3 + i] - obs[i]);
    }
    const std::array<double, 3> rot = Mat2Euler(d->site_xmat + 9 * site);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(obs[11 + i], rot[i]);
    if (env.params().block_gripper) {
      double object_vel[6];
      mj_objectVelocity(m, d, mjOBJ_SITE, site, object_vel, 0);
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(obs[14 + i], object_vel[3 + i] * kDt - obs[20 + i], 1e-9);  // relative
        EXPECT_NEAR(obs[17 + i], object_vel[i] * kDt, 1e-9);
      }
    }
  }
}

TEST(FetchObservationTest, ReachIgnoresTheGripperCommand) {
  FetchEnv open(TaskId::kReach), closed(TaskId::kReach);
  open.Reset(3);
  closed.Reset(3);
  for (Action a : RandomActions(10, 3)) {
    a[3] = 1.0;
    open.Step(a.data());
    a[3] = -1.0;
    closed.Step(a.data());
    EXPECT_TRUE(SameBits(open.observation(), closed.observation()));
  }
}

// ---------------------------------------------------------------------------------------------
// Object and goal sampling
// ---------------------------------------------------------------------------------------------

TEST(FetchSamplingTest, ReachGoalsWithinTargetRange) {
  FetchEnv env(TaskId::kReach);
  std::array<double, 3> widest{};
  for (uint64_t seed = 0; seed < 300; ++seed) {
    env.Reset(seed);
    for (int i = 0; i < 3; ++i) {
      const double offset = env.desired_goal()[i] - env.initial_gripper_xpos()[i];
      EXPECT_LE(std::abs(offset), 0.15);
      widest[i] = std::max(widest[i], std::abs(offset));
    }
  }
  for (double w : widest) EXPECT_GT(w, 0.14);  // the whole range is used, z included
}

TEST(FetchSamplingTest, ObjectPlacedAwayFromGripperWithinRange) {
  for (TaskId task : kObjectTasks) {
    FetchEnv env(task);
    const double range = env.params().obj_range;
    const auto& g0 = env.initial_gripper_xpos();
    for (uint64_t seed = 0; seed < 200; ++seed) {
      env.Reset(seed);
      const double dx = env.observation()[3] - g0[0], dy = env.observation()[4] - g0[1];
      EXPECT_GE(std::hypot(dx, dy), 0.1) << env.params().name << " seed " << seed;
      EXPECT_LE(std::abs(dx), range + 1e-6);
      EXPECT_LE(std::abs(dy), range + 1e-6);
    }
  }
}

TEST(FetchSamplingTest, ObjectGoalsOnTableOrInTheAir) {
  for (TaskId task : kObjectTasks) {
    FetchEnv env(task);
    const TaskParams& p = env.params();
    const double h = env.height_offset();
    int air = 0;
    constexpr int kSeeds = 1000;
    for (uint64_t seed = 0; seed < kSeeds; ++seed) {
      env.Reset(seed);
      const auto& goal = env.desired_goal();
      for (int i = 0; i < 2; ++i) {
        const double centre = env.initial_gripper_xpos()[i] + p.target_offset[i];
        EXPECT_LE(std::abs(goal[i] - centre), p.target_range);
      }
      if (goal[2] == h) continue;
      ++air;
      EXPECT_GT(goal[2], h);
      EXPECT_LE(goal[2], h + 0.45);
    }
    if (p.target_in_the_air) {
      EXPECT_GT(air, 0.45 * kSeeds) << p.name;  // the 50 % air rule
      EXPECT_LT(air, 0.55 * kSeeds) << p.name;
    } else {
      EXPECT_EQ(air, 0) << p.name;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Determinism (v4 reset: mj_resetData, settled state restored)
// ---------------------------------------------------------------------------------------------

TEST(FetchDeterminismTest, SameSeedSameEpisodeBitForBit) {
  for (TaskId task : kAllTasks) {
    FetchEnv a(task), b(task);
    // Dirty `a` first: warmstart, ctrl and mocap must not leak into the next episode.
    a.Reset(99);
    for (const Action& act : RandomActions(30, 5)) a.Step(act.data());
    a.Reset(42);
    b.Reset(42);
    ASSERT_TRUE(SameBits(a.observation(), b.observation())) << a.params().name;
    ASSERT_TRUE(SameBits(a.desired_goal(), b.desired_goal()));
    for (const Action& act : RandomActions(kMaxEpisodeSteps, 6)) {
      a.Step(act.data());
      b.Step(act.data());
      ASSERT_TRUE(SameBits(a.observation(), b.observation())) << a.params().name;
    }
  }
}

TEST(FetchDeterminismTest, DifferentSeedsDiffer) {
  for (TaskId task : kAllTasks) {
    FetchEnv env(task);
    env.Reset(1);
    const std::array<double, 3> goal = env.desired_goal();
    const std::vector<double> obs = env.observation();
    env.Reset(2);
    EXPECT_FALSE(SameBits(goal, env.desired_goal()));
    if (env.params().has_object) {
      EXPECT_FALSE(SameBits(obs, env.observation()));  // the object moved
    }
  }
}

// ---------------------------------------------------------------------------------------------
// mat2euler: inverts R = Rx(ex) Ry(ey) Rz(ez), as MuJoCo's eulerseq "xyz"
// ---------------------------------------------------------------------------------------------

std::array<double, 9> RotationXyz(double ex, double ey, double ez) {
  const double x_axis[3] = {1, 0, 0}, y_axis[3] = {0, 1, 0}, z_axis[3] = {0, 0, 1};
  double qx[4], qy[4], qz[4], qxy[4], q[4];
  mju_axisAngle2Quat(qx, x_axis, ex);
  mju_axisAngle2Quat(qy, y_axis, ey);
  mju_axisAngle2Quat(qz, z_axis, ez);
  mju_mulQuat(qxy, qx, qy);
  mju_mulQuat(q, qxy, qz);
  std::array<double, 9> mat{};
  mju_quat2Mat(mat.data(), q);
  return mat;
}

TEST(Mat2EulerTest, IdentityIsZero) {
  const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  for (double e : Mat2Euler(identity)) EXPECT_EQ(e, 0.0);
}

TEST(Mat2EulerTest, RecoversIntrinsicXyzAngles) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> roll(-3.0, 3.0), pitch(-1.5, 1.5);
  for (int i = 0; i < 200; ++i) {
    const double ex = roll(rng), ey = pitch(rng), ez = roll(rng);
    const std::array<double, 3> e = Mat2Euler(RotationXyz(ex, ey, ez).data());
    EXPECT_NEAR(e[0], ex, 1e-9);
    EXPECT_NEAR(e[1], ey, 1e-9);
    EXPECT_NEAR(e[2], ez, 1e-9);
  }
}

TEST(Mat2EulerTest, GimbalLockGivesTheSameRotation) {
  // Rx(a) Ry(pi/2) Rz(c) written out: only a + c = s is defined, and cy = 0 exactly.
  const double s = 0.1;
  const double mat[9] = {0, 0, 1, std::sin(s), std::cos(s), 0, -std::cos(s), std::sin(s), 0};
  const std::array<double, 3> e = Mat2Euler(mat);
  EXPECT_EQ(e[0], 0.0);
  const std::array<double, 9> back = RotationXyz(e[0], e[1], e[2]);
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(back[i], mat[i], 1e-12);
}

}  // namespace
}  // namespace bdrl::sim
