// FetchEnv: the four sparse-reward Fetch tasks (Reach, Push, PickAndPlace, Slide) on MuJoCo 2.2,
// rebuilt as docs/tasks.md describes. A plain library: no LCM, no threads.
//
// Observation, velocities already multiplied by dt = 0.04 s:
//   object tasks (25): grip_pos(3) object_pos(3) object_rel_pos(3) gripper_state(2, r then l)
//                      object_rot(3, mat2euler) object_velp(3, relative) object_velr(3)
//                      grip_velp(3) gripper_vel(2)
//   Reach (10):        grip_pos(3) gripper_state(2) grip_velp(3) gripper_vel(2)
// Action (4): (dx, dy, dz, gripper) in [-1, 1], clipped; dx..dz scaled by 0.05 m.
// Reward: -1 if ||achieved - desired|| > 0.05 else 0; success: distance < 0.05.
// Episodes are truncated (never terminated) after 50 steps.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "rl/goal_reward.h"

struct mjModel_;
struct mjData_;

namespace bdrl::sim {

enum class TaskId { kReach = 0, kPush = 1, kPickAndPlace = 2, kSlide = 3 };

// Per-task parameters (docs/tasks.md, "At a glance").
struct TaskParams {
  TaskId id;
  const char* name;        // "FetchReach", ...
  const char* model_file;  // relative to the model directory, e.g. "reach/task.xml"
  bool has_object;
  bool block_gripper;
  bool target_in_the_air;  // PickAndPlace's 50 % air rule (Reach ignores it)
  double gripper_extra_height;
  std::array<double, 3> target_offset;
  double obj_range;
  double target_range;
};

inline constexpr int kActionDim = 4;
inline constexpr int kGoalDim = 3;
inline constexpr int kMaxEpisodeSteps = 50;
inline constexpr int kSubsteps = 20;
inline constexpr double kDistanceThreshold = rl::kGoalDistanceThreshold;

const TaskParams& GetTaskParams(TaskId task);
// Accepts "FetchReach", "Reach" or "reach" (likewise for the others, "pick_and_place" too).
std::optional<TaskId> ParseTask(std::string_view name);
// Directory holding the task models (compile-time default; overridable by flags).
std::string DefaultModelDir();

// Sparse reward -(d > 0.05), for one pair or a batch (hindsight relabelling).
double ComputeReward(const double* achieved_goal, const double* desired_goal);
void ComputeReward(const double* achieved_goals, const double* desired_goals, int n,
                   double* rewards);
bool IsSuccess(const double* achieved_goal, const double* desired_goal);
// gym's rotations.mat2euler of a row-major 3x3 rotation: (ex, ey, ez) with
// R = Rx(ex) Ry(ey) Rz(ez).
std::array<double, 3> Mat2Euler(const double* mat);

struct StepResult {
  double reward = 0.0;
  bool success = false;
  bool truncated = false;  // elapsed_steps() reached kMaxEpisodeSteps
};

class FetchEnv {
 public:
  // Loads <model_dir>/<task model>, runs the one-time setup and settling (200 physics steps).
  // Throws std::runtime_error with MuJoCo's message when the model does not load.
  explicit FetchEnv(TaskId task, const std::string& model_dir = DefaultModelDir());
  ~FetchEnv();
  FetchEnv(const FetchEnv&) = delete;
  FetchEnv& operator=(const FetchEnv&) = delete;

  // Restores the settled state, samples object and goal from `seed`.
  // grasped: start instead from the recorded state with the object held in the closed gripper
  // (HER paper, Andrychowicz et al. 2017, Sec. 4.1: half of the PickAndPlace training episodes
  // start so, to ease exploration); the goal is the one `seed` gives a standard start.
  // Throws std::invalid_argument for grasped on a task without an object and free fingers.
  void Reset(uint64_t seed, bool grasped = false);
  bool can_start_grasped() const { return params_.has_object && !params_.block_gripper; }
  bool started_grasped() const { return started_grasped_; }
  // One env step (20 physics steps). action must hold kActionDim finite values.
  // Throws std::invalid_argument on NaN/Inf, std::logic_error before the first Reset.
  StepResult Step(const double* action);

  TaskId task() const { return params_.id; }
  const TaskParams& params() const { return params_; }
  int observation_dim() const { return params_.has_object ? 25 : 10; }
  const std::vector<double>& observation() const { return observation_; }
  const std::array<double, 3>& achieved_goal() const { return achieved_goal_; }
  const std::array<double, 3>& desired_goal() const { return desired_goal_; }
  int elapsed_steps() const { return elapsed_steps_; }
  bool has_reset() const { return has_reset_; }
  double sim_time() const;

  // Settled values recorded at setup (docs/tasks.md lists them per task).
  const std::array<double, 3>& initial_gripper_xpos() const { return initial_gripper_xpos_; }
  double height_offset() const { return height_offset_; }

  // State for rendering: qpos (nq values) plus the goal. SetRenderState runs mj_forward.
  int nq() const;
  void GetQpos(double* qpos) const;
  void SetRenderState(const double* qpos, const double* desired_goal);

  // Finger joint positions (r, l), metres.
  std::array<double, 2> finger_qpos() const;

  const mjModel_* model() const { return model_; }
  const mjData_* data() const { return data_; }

 private:
  void Setup();
  void RecordGraspedState();
  // ctrl_set_action + mocap_set_action, then kSubsteps physics steps; a is clipped and finite.
  void ApplyAction(const double* a);
  void ComputeObservation();
  void SampleObject(bool place);
  void SampleGoal();
  void PlaceTargetSite();  // visual only: moves the target0 site onto desired_goal_

  TaskParams params_;
  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
  std::mt19937_64 rng_;
  // ids resolved once at load
  int grip_site_ = -1, object_site_ = -1, target_site_ = -1, gripper_body_ = -1;
  int mocap_id_ = -1, object_qpos_adr_ = -1, r_finger_qpos_ = -1, l_finger_qpos_ = -1;
  int r_finger_dof_ = -1, l_finger_dof_ = -1;
  // settled reset state
  double initial_time_ = 0.0;
  std::vector<double> initial_qpos_, initial_qvel_;
  std::vector<double> grasped_qpos_, grasped_qvel_;  // empty unless can_start_grasped()
  std::array<double, 3> initial_gripper_xpos_{};
  double height_offset_ = 0.0;
  // current episode
  std::vector<double> observation_;
  std::array<double, 3> achieved_goal_{}, desired_goal_{};
  int elapsed_steps_ = 0;
  bool has_reset_ = false;
  bool started_grasped_ = false;
  // scratch for Jacobians (3 x nv each), allocated once
  std::vector<double> jacp_, jacr_;
};

}  // namespace bdrl::sim
