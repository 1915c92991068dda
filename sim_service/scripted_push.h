// ScriptedPush: a hand-written FetchPush controller (94/100 successes on the models here,
// tests/sim_service/fetch_env_scripted_physics_test.cc). Rise, go 6 cm behind the block on the
// block-goal line, descend to table level, push toward the goal, re-align when the lateral
// error exceeds 3 cm. Used by the physics tests and as a source of demonstrations.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "sim_service/fetch_env.h"

namespace bdrl::sim {

class ScriptedPush {
 public:
  using Action = std::array<double, kActionDim>;
  using Vec3 = std::array<double, 3>;

  // obs: the 25-value object-task observation; goal: the desired goal.
  Action operator()(const double* obs, const double* goal) {
    const Vec3 grip{obs[0], obs[1], obs[2]};
    const Vec3 block{obs[3], obs[4], obs[5]};
    const double gx = goal[0] - block[0], gy = goal[1] - block[1];
    const double distance = std::max(std::hypot(gx, gy), 1e-9);
    const double ux = gx / distance, uy = gy / distance;  // push direction
    // Gripper offset from the block, along and across the push line.
    const double rx = grip[0] - block[0], ry = grip[1] - block[1];
    const double along = rx * ux + ry * uy, across = -rx * uy + ry * ux;
    if (pushing_ && (std::abs(across) > kRealignLateral || along > 0.0)) pushing_ = false;
    const Vec3 behind{block[0] - kBehind * ux, block[1] - kBehind * uy, 0.0};
    if (!pushing_) {
      const double miss = std::hypot(behind[0] - grip[0], behind[1] - grip[1]);
      if (miss > kPlaceTolerance) {
        const double safe_z = block[2] + kClearance;
        if (grip[2] < safe_z - 0.01) return MoveToward(grip, {grip[0], grip[1], safe_z}, kGain, 0);
        return MoveToward(grip, {behind[0], behind[1], safe_z}, kGain, 0.0);
      }
      if (grip[2] > block[2] + kZTolerance) {
        return MoveToward(grip, {behind[0], behind[1], block[2] - kPress}, kGain, 0.0);
      }
      pushing_ = true;
    }
    // Aim the gripper at the contact point behind the goal, steering back onto the line.
    const Vec3 aim{goal[0] - kContact * ux, goal[1] - kContact * uy, block[2] - kPress};
    Action a = MoveToward(grip, aim, kPushGain, 0.0);
    a[0] = std::clamp(a[0] + kLateralGain * across * uy, -1.0, 1.0);
    a[1] = std::clamp(a[1] - kLateralGain * across * ux, -1.0, 1.0);
    return a;
  }

 private:
  static Action MoveToward(const Vec3& from, const Vec3& target, double gain, double gripper) {
    Action a{};
    for (int i = 0; i < 3; ++i) a[i] = std::clamp(gain * (target[i] - from[i]), -1.0, 1.0);
    a[3] = gripper;
    return a;
  }

  static constexpr double kGain = 2.0 / 0.05;
  static constexpr double kPushGain = 10.0;  // slower near the goal: the block slides on
  static constexpr double kLateralGain = 20.0;
  static constexpr double kBehind = 0.06;
  static constexpr double kContact = 0.04;    // block half-size plus finger half-depth
  static constexpr double kClearance = 0.06;  // fingertips above the block top
  static constexpr double kPress = 0.01;      // aim below the block centre: table level
  static constexpr double kPlaceTolerance = 0.015;
  static constexpr double kZTolerance = 0.01;
  static constexpr double kRealignLateral = 0.03;
  bool pushing_ = false;
};

}  // namespace bdrl::sim
