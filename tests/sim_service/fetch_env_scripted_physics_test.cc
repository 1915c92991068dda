// Scripted controllers on the rebuilt Fetch tasks, against the success counts measured on the
// original models in MuJoCo 2.2.2. Success is read at the last (50th) step.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <iostream>

#include "sim_service/fetch_env.h"
#include "sim_service/scripted_push.h"

namespace bdrl::sim {
namespace {

using Action = std::array<double, kActionDim>;
using Vec3 = std::array<double, 3>;

constexpr int kEpisodes = 100;

Vec3 Slice3(const std::vector<double>& v, int offset) {
  return {v[offset], v[offset + 1], v[offset + 2]};
}

Action MoveToward(const Vec3& from, const Vec3& target, double gain, double gripper) {
  Action a{};
  for (int i = 0; i < 3; ++i) a[i] = std::clamp(gain * (target[i] - from[i]), -1.0, 1.0);
  a[3] = gripper;
  return a;
}

struct Tally {
  int successes = 0;
  int air_goals = 0;  // goals above the table (PickAndPlace's 50 % rule)
  int air_successes = 0;
};

// Runs kEpisodes seeded episodes with a fresh `make_policy()` each; success at the last step.
template <typename MakePolicy>
Tally RunEpisodes(TaskId task, MakePolicy make_policy) {
  FetchEnv env(task);
  Tally tally;
  for (int episode = 0; episode < kEpisodes; ++episode) {
    env.Reset(static_cast<uint64_t>(1000 + episode));
    auto policy = make_policy();
    StepResult result;
    while (!result.truncated) {
      const Action a = policy(env);
      result = env.Step(a.data());
    }
    const bool air = env.params().has_object && env.desired_goal()[2] > env.height_offset();
    tally.successes += result.success ? 1 : 0;
    tally.air_goals += air ? 1 : 0;
    tally.air_successes += air && result.success ? 1 : 0;
  }
  std::cout << GetTaskParams(task).name << ": " << tally.successes << "/" << kEpisodes
            << " (air goals " << tally.air_successes << "/" << tally.air_goals << ")\n";
  return tally;
}

// ---------------------------------------------------------------------------------------------
// Reach: greedy P-controller a = clip(2 (goal - grip) / 0.05) (20/20 on the original).
// ---------------------------------------------------------------------------------------------

TEST(FetchEnvScriptedTest, ProportionalReachSucceeds) {
  const Tally tally = RunEpisodes(TaskId::kReach, [] {
    return [](const FetchEnv& env) {
      const Vec3 grip = Slice3(env.observation(), 0);
      return MoveToward(grip, env.desired_goal(), 2.0 / 0.05, 0.0);
    };
  });
  EXPECT_GE(tally.successes, 95);
}

// ---------------------------------------------------------------------------------------------
// PickAndPlace: hover above the block with open fingers, descend to its centre, close for 3
// steps, carry it to the goal (100/100 on the original).
// ---------------------------------------------------------------------------------------------

class PickAndPlaceScript {
 public:
  Action operator()(const FetchEnv& env) {
    const Vec3 grip = Slice3(env.observation(), 0);
    const Vec3 block = Slice3(env.observation(), 3);
    if (close_steps_ >= kCloseSteps) {  // carry: move the block itself onto the goal
      const Vec3 target = env.desired_goal();
      Vec3 aim{};
      for (int i = 0; i < 3; ++i) aim[i] = grip[i] + target[i] - block[i];
      return MoveToward(grip, aim, kGain, -1.0);
    }
    const double xy_error = std::hypot(block[0] - grip[0], block[1] - grip[1]);
    if (close_steps_ == 0 && xy_error > kXyTolerance) {  // hover, fingers opening
      return MoveToward(grip, {block[0], block[1], block[2] + kHoverHeight}, kGain, 1.0);
    }
    if (close_steps_ == 0 && grip[2] - block[2] > kZTolerance) {  // descend
      return MoveToward(grip, block, kGain, 1.0);
    }
    ++close_steps_;  // close around the block
    return MoveToward(grip, block, kGain, -1.0);
  }

 private:
  static constexpr double kGain = 2.0 / 0.05;
  // Fingertips reach 1.85 cm below the grip site; 5 cm above the centre clears the block top.
  static constexpr double kHoverHeight = 0.05;
  static constexpr double kXyTolerance = 0.01;
  static constexpr double kZTolerance = 0.01;
  static constexpr int kCloseSteps = 3;
  int close_steps_ = 0;
};

TEST(FetchEnvScriptedTest, ScriptedPickAndPlaceSucceeds) {
  const Tally tally = RunEpisodes(TaskId::kPickAndPlace, [] { return PickAndPlaceScript(); });
  EXPECT_GE(tally.successes, 90);
  // The block is really lifted: most air goals are reached too (57/57 on the original).
  EXPECT_GT(tally.air_goals, 30);
  EXPECT_GE(tally.air_successes, tally.air_goals * 9 / 10);
}

// ---------------------------------------------------------------------------------------------
// Push: rise, go 6 cm behind the block on the block-goal line, descend to table level, push
// toward the goal, re-align when the lateral error exceeds 3 cm (84/100 on the original).
// ---------------------------------------------------------------------------------------------

class PushScript {
 public:
  Action operator()(const FetchEnv& env) {
    return script_(env.observation().data(), env.desired_goal().data());
  }

 private:
  ScriptedPush script_;
};

TEST(FetchEnvScriptedTest, ScriptedPushSucceeds) {
  const Tally tally = RunEpisodes(TaskId::kPush, [] { return PushScript(); });
  EXPECT_GE(tally.successes, 70);
}

}  // namespace
}  // namespace bdrl::sim
