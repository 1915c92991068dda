// Physics of the rebuilt Fetch models against values measured on the original models in
// MuJoCo 2.2.2 (docs/tasks.md): settled state, per-step motion, the PickAndPlace gripper,
// scripted controllers.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <iostream>
#include <stdexcept>
#include <vector>

#include "sim_service/fetch_env.h"

namespace bdrl::sim {
namespace {

using Action = std::array<double, kActionDim>;
using Vec3 = std::array<double, 3>;

constexpr TaskId kAllTasks[] = {TaskId::kReach, TaskId::kPush, TaskId::kPickAndPlace,
                                TaskId::kSlide};

Vec3 Slice3(const std::vector<double>& v, int offset) {
  return {v[offset], v[offset + 1], v[offset + 2]};
}

double Norm(double x, double y, double z = 0.0) { return std::sqrt(x * x + y * y + z * z); }

// ---------------------------------------------------------------------------------------------
// Settled state (the table of settled values in docs/tasks.md)
// ---------------------------------------------------------------------------------------------

struct SettledReference {
  TaskId task;
  Vec3 grip;
  double height_offset;  // 0 where the task has no object
};

constexpr SettledReference kSettled[] = {
    {TaskId::kReach, {1.34186, 0.74910, 0.53471}, 0.0},
    {TaskId::kPush, {1.34821, 0.74895, 0.41362}, 0.42470},
    {TaskId::kPickAndPlace, {1.34196, 0.74910, 0.53471}, 0.42470},
    {TaskId::kSlide, {0.99612, 0.74891, 0.41267}, 0.41402},
};

TEST(FetchEnvPhysicsTest, SettledGripAndObjectHeightMatchSpec) {
  for (const SettledReference& ref : kSettled) {
    FetchEnv env(ref.task);
    const Vec3& g = env.initial_gripper_xpos();
    const double error = Norm(g[0] - ref.grip[0], g[1] - ref.grip[1], g[2] - ref.grip[2]);
    std::cout << env.params().name << " settled grip (" << g[0] << ", " << g[1] << ", " << g[2]
              << ") error " << error << " m, height_offset " << env.height_offset() << "\n";
    EXPECT_LT(error, 0.01) << env.params().name;
    if (env.params().has_object) {
      EXPECT_NEAR(env.height_offset(), ref.height_offset, 0.002) << env.params().name;
    }
    EXPECT_NEAR(env.sim_time(), 0.4, 1e-9);  // 10 x 20 substeps of 2 ms
  }
}

TEST(FetchEnvPhysicsTest, ResetRestoresSettledObservation) {
  for (TaskId task : kAllTasks) {
    FetchEnv env(task);
    env.Reset(3);
    const Vec3 grip = Slice3(env.observation(), 0);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(grip[i], env.initial_gripper_xpos()[i], 1e-4);
    EXPECT_NEAR(env.sim_time(), 0.4, 1e-9);
    if (env.params().has_object) {
      // Object z is the settled one; height_offset was read one substep stale (site positions
      // after mj_step lag qpos by one substep), as the original reads it.
      EXPECT_NEAR(env.observation()[5], env.height_offset(), 1e-4);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Action mapping: about 0.029 to 0.033 m of grip motion per step under a = (1, 0, 0, 0)
// ---------------------------------------------------------------------------------------------

TEST(FetchEnvPhysicsTest, ConstantPlusXMovesAboutThreeCentimetresPerStep) {
  constexpr int kSteps = 5;
  for (TaskId task : kAllTasks) {
    FetchEnv env(task);
    env.Reset(11);
    const Action a{1.0, 0.0, 0.0, 0.0};
    double x = env.observation()[0];
    const double x_start = x;
    for (int s = 0; s < kSteps; ++s) {
      env.Step(a.data());
      const double dx = env.observation()[0] - x;
      x = env.observation()[0];
      // The first step starts from rest (and, in Push/Slide, from friction on the table).
      if (s > 0) {
        EXPECT_GE(dx, 0.025) << env.params().name << " step " << s;
        EXPECT_LE(dx, 0.035) << env.params().name << " step " << s;
      }
      EXPECT_NEAR(env.observation()[1], env.initial_gripper_xpos()[1], 0.005);
    }
    const double mean = (x - x_start) / kSteps;
    EXPECT_GE(mean, 0.025) << env.params().name;
    EXPECT_LE(mean, 0.035) << env.params().name;
  }
}

TEST(FetchEnvPhysicsTest, MocapReanchoredToGripperThenOffset) {
  for (TaskId task : kAllTasks) {
    FetchEnv env(task);
    env.Reset(6);
    const mjModel* m = env.model();
    const mjData* d = env.data();
    const int body = mj_name2id(m, mjOBJ_BODY, "robot0:gripper_link");
    const int mocap = m->body_mocapid[mj_name2id(m, mjOBJ_BODY, "robot0:mocap")];
    const Action a{0.4, -0.6, 0.2, 0.0};
    for (int s = 0; s < 3; ++s) {
      double pos[3], quat[4];
      for (int i = 0; i < 3; ++i) pos[i] = d->xpos[3 * body + i] + 0.05 * a[i];
      // quat + (1, 0, 1, 0), a blend that MuJoCo normalises in place, not a fixed target.
      const double add[4] = {1.0, 0.0, 1.0, 0.0};
      for (int i = 0; i < 4; ++i) quat[i] = d->xquat[4 * body + i] + add[i];
      mju_normalize4(quat);
      env.Step(a.data());
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(d->mocap_pos[3 * mocap + i], pos[i], 1e-12);
      for (int i = 0; i < 4; ++i) EXPECT_NEAR(d->mocap_quat[4 * mocap + i], quat[i], 1e-12);
    }
  }
}

TEST(FetchEnvPhysicsTest, ActionsAreClippedToTheUnitBox) {
  for (TaskId task : {TaskId::kReach, TaskId::kPickAndPlace}) {
    FetchEnv clipped(task), wild(task);
    clipped.Reset(7);
    wild.Reset(7);
    const Action inside{1.0, -1.0, 1.0, 1.0}, outside{5.0, -3.0, 2.0, 9.0};
    for (int s = 0; s < 3; ++s) {
      clipped.Step(inside.data());
      wild.Step(outside.data());
    }
    ASSERT_EQ(clipped.observation().size(), wild.observation().size());
    EXPECT_EQ(std::memcmp(clipped.observation().data(), wild.observation().data(),
                          clipped.observation().size() * sizeof(double)),
              0);
  }
}

TEST(FetchEnvPhysicsTest, ZeroActionHoldsTheGripper) {
  FetchEnv env(TaskId::kReach);
  env.Reset(5);
  const Action zero{};
  for (int s = 0; s < 20; ++s) env.Step(zero.data());
  const Vec3 grip = Slice3(env.observation(), 0);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(grip[i], env.initial_gripper_xpos()[i], 0.005);
}

TEST(FetchEnvPhysicsTest, PickAndPlaceFingersOpenWithinTwoSteps) {
  for (double command : {1.0, 0.1}) {
    FetchEnv env(TaskId::kPickAndPlace);
    env.Reset(2);
    const Action open{0.0, 0.0, 0.0, command};
    env.Step(open.data());
    env.Step(open.data());
    const auto q = env.finger_qpos();
    EXPECT_GE(q[0], 0.049) << "a3 = " << command;
    EXPECT_GE(q[1], 0.049) << "a3 = " << command;
    EXPECT_LE(q[0], 0.055);  // the soft joint limit at 0.05 overshoots by a few mm
    EXPECT_DOUBLE_EQ(env.observation()[9], q[0]);  // gripper_state is (r, l)
    EXPECT_DOUBLE_EQ(env.observation()[10], q[1]);
    // a3 = 0 holds the current width: the servo target is q itself (ctrl = q + a3).
    const Action hold{};
    for (int s = 0; s < 3; ++s) env.Step(hold.data());
    EXPECT_GE(env.finger_qpos()[0], 0.04);  // relaxes from the limit overshoot, stays open
    EXPECT_GE(env.finger_qpos()[1], 0.04);
    // Closing from fully open takes about 3 steps, as on the original.
    const Action close{0.0, 0.0, 0.0, -1.0};
    for (int s = 0; s < 4; ++s) env.Step(close.data());
    EXPECT_LT(env.finger_qpos()[0], 0.005);
    EXPECT_LT(env.finger_qpos()[1], 0.005);
  }
}

TEST(FetchEnvPhysicsTest, BlockedFingersStayAtZero) {
  for (TaskId task : {TaskId::kReach, TaskId::kPush, TaskId::kSlide}) {
    FetchEnv env(task);
    env.Reset(4);
    const Action a{0.2, -0.3, 0.1, 1.0};
    env.Step(a.data());
    EXPECT_EQ(env.finger_qpos()[0], 0.0);
    EXPECT_EQ(env.finger_qpos()[1], 0.0);
  }
}

TEST(FetchEnvPhysicsTest, ObjectsStayStillWhenUntouched) {
  for (TaskId task : {TaskId::kPush, TaskId::kPickAndPlace, TaskId::kSlide}) {
    FetchEnv env(task);
    env.Reset(8);
    const Vec3 start = Slice3(env.observation(), 3);
    const Action zero{};
    for (int s = 0; s < kMaxEpisodeSteps; ++s) env.Step(zero.data());
    const Vec3 end = Slice3(env.observation(), 3);
    // The Slide puck creeps about 2 mm per episode from its settled velocity, as on the original.
    EXPECT_LT(Norm(end[0] - start[0], end[1] - start[1], end[2] - start[2]), 0.005)
        << env.params().name;
  }
}

// ---------------------------------------------------------------------------------------------
// Grasped start (HER paper Sec. 4.1's exploration aid for PickAndPlace)
// ---------------------------------------------------------------------------------------------

TEST(FetchEnvPhysicsTest, GraspedStartHoldsTheBlockInTheClosedFingers) {
  FetchEnv env(TaskId::kPickAndPlace);
  env.Reset(11, /*grasped=*/true);
  EXPECT_TRUE(env.started_grasped());
  const std::vector<double>& o = env.observation();
  const Vec3 rel = Slice3(o, 6);  // object_rel_pos
  std::cout << "grasped start: object_rel_pos (" << rel[0] << ", " << rel[1] << ", " << rel[2]
            << "), fingers " << o[9] << " " << o[10] << "\n";
  EXPECT_LT(Norm(rel[0], rel[1], rel[2]), 0.02);  // the block sits on the grip site
  EXPECT_GT(o[5], env.height_offset() + 0.08);    // held in the air, well above the table
  for (int k = 9; k <= 10; ++k) EXPECT_NEAR(o[k], 0.024, 0.002);  // closed on the 5 cm block
  // Lifting with closed fingers carries the block; opening them drops it.
  const Action up_closed = {0.0, 0.0, 1.0, -1.0};
  const double z0 = o[5];
  for (int t = 0; t < 3; ++t) env.Step(up_closed.data());
  EXPECT_GT(env.observation()[5], z0 + 0.05);
  const Vec3 held = Slice3(env.observation(), 6);
  EXPECT_LT(Norm(held[0], held[1], held[2]), 0.02);
  const Action open = {0.0, 0.0, 0.0, 1.0};
  for (int t = 0; t < 15; ++t) env.Step(open.data());
  EXPECT_NEAR(env.observation()[5], env.height_offset(), 0.01);  // back on the table
}

TEST(FetchEnvPhysicsTest, GraspedStartKeepsTheStandardGoalAndIsDeterministic) {
  FetchEnv env(TaskId::kPickAndPlace);
  for (uint64_t seed : {3u, 4u, 5u}) {
    env.Reset(seed);
    const Vec3 goal = env.desired_goal();
    const Vec3 object = Slice3(env.observation(), 3);
    env.Reset(seed, true);
    const std::vector<double> first = env.observation();
    EXPECT_EQ(env.desired_goal(), goal) << "seed " << seed;
    EXPECT_GT(Norm(first[3] - object[0], first[4] - object[1], first[5] - object[2]), 0.05);
    env.Reset(seed + 100, true);
    env.Reset(seed, true);
    EXPECT_EQ(env.observation(), first);  // one recorded state, bit for bit
    env.Reset(seed);
    EXPECT_FALSE(env.started_grasped());
    EXPECT_EQ(Slice3(env.observation(), 3), object);
  }
}

TEST(FetchEnvPhysicsTest, GraspedStartNeedsAnObjectAndFreeFingers) {
  for (TaskId task : {TaskId::kReach, TaskId::kPush, TaskId::kSlide}) {
    FetchEnv env(task);
    EXPECT_FALSE(env.can_start_grasped());
    EXPECT_THROW(env.Reset(1, true), std::invalid_argument) << env.params().name;
  }
  EXPECT_TRUE(FetchEnv(TaskId::kPickAndPlace).can_start_grasped());
}

}  // namespace
}  // namespace bdrl::sim
