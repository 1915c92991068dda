#include "sim_service/fetch_env.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>

namespace bdrl::sim {
namespace {

// ---------------------------------------------------------------------------------------------
// Task table (docs/tasks.md, "At a glance")
// ---------------------------------------------------------------------------------------------

// clang-format off
constexpr TaskParams kTasks[] = {
    // id, name, model file, has_object, block_gripper, target_in_the_air,
    // gripper_extra_height, target_offset, obj_range, target_range
    {TaskId::kReach, "FetchReach", "reach/task.xml", false, true, true,
     0.2, {0.0, 0.0, 0.0}, 0.15, 0.15},
    {TaskId::kPush, "FetchPush", "push/task.xml", true, true, false,
     0.0, {0.0, 0.0, 0.0}, 0.15, 0.15},
    {TaskId::kPickAndPlace, "FetchPickAndPlace", "pick_and_place/task.xml", true, false, true,
     0.2, {0.0, 0.0, 0.0}, 0.15, 0.15},
    {TaskId::kSlide, "FetchSlide", "slide/task.xml", true, true, false,
     -0.02, {0.4, 0.0, 0.0}, 0.1, 0.3},
};
// clang-format on

// Object initial_qpos (x, y, z) by TaskId, used only while settling; quat 1 0 0 0.
constexpr double kObjectSettlePos[][3] = {
    {0.0, 0.0, 0.0}, {1.25, 0.53, 0.4}, {1.25, 0.53, 0.4}, {1.7, 1.1, 0.41}};

// Setup mocap offset from the qpos0 grip site; z adds gripper_extra_height.
constexpr double kGripperTargetOffset[3] = {-0.498, 0.005, -0.431};
constexpr int kSettleSteps = 10;                      // 10 x kSubsteps = 200 physics steps = 0.4 s
constexpr double kPosCtrlScale = 0.05;                // metres per unit action
constexpr double kRotCtrl[4] = {1.0, 0.0, 1.0, 0.0};  // added to the gripper quat
constexpr double kAirGoalProbability = 0.5;           // share of PickAndPlace goals in the air
constexpr double kAirGoalMaxHeight = 0.45;
constexpr double kMinObjectGripperDistance = 0.1;  // least object-gripper xy distance at reset
// Grasped start: each finger's inner face is 0.0009 m from the grip axis at q = 0, so q = 0.0245
// leaves the 0.05 m block 0.0004 m of play per side before the fingers close on it; then
// kGraspSettleSteps env steps of a closing, motionless gripper seat the grip.
constexpr double kGraspFingerQpos = 0.0245;
constexpr int kGraspSettleSteps = 10;

int RequireId(const mjModel* m, mjtObj type, const char* name) {
  int id = mj_name2id(m, type, name);
  if (id < 0) throw std::runtime_error(std::string("model lacks ") + name);
  return id;
}

// (Jp or Jr at a site) x qvel x dt, into out[3]; jac holds 3 x nv.
void JacTimesQvel(const mjModel* m, const mjData* d, const double* jac, double dt, double* out) {
  for (int r = 0; r < 3; ++r) {
    double sum = 0.0;
    for (int c = 0; c < m->nv; ++c) sum += jac[r * m->nv + c] * d->qvel[c];
    out[r] = sum * dt;
  }
}

}  // namespace

const TaskParams& GetTaskParams(TaskId task) { return kTasks[static_cast<int>(task)]; }

std::optional<TaskId> ParseTask(std::string_view name) {
  std::string key;
  for (char c : name) {
    if (c != '_') key.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  if (key.rfind("fetch", 0) == 0) key.erase(0, 5);
  if (key == "reach") return TaskId::kReach;
  if (key == "push") return TaskId::kPush;
  if (key == "pickandplace") return TaskId::kPickAndPlace;
  if (key == "slide") return TaskId::kSlide;
  return std::nullopt;
}

std::string DefaultModelDir() { return BDRL_MODEL_DIR; }

// ---------------------------------------------------------------------------------------------
// Reward and success
// ---------------------------------------------------------------------------------------------

double ComputeReward(const double* achieved_goal, const double* desired_goal) {
  return rl::SparseGoalReward(rl::GoalDistance(achieved_goal, desired_goal, kGoalDim));
}

void ComputeReward(const double* achieved_goals, const double* desired_goals, int n,
                   double* rewards) {
  for (int i = 0; i < n; ++i) {
    rewards[i] = ComputeReward(achieved_goals + kGoalDim * i, desired_goals + kGoalDim * i);
  }
}

bool IsSuccess(const double* achieved_goal, const double* desired_goal) {
  return rl::GoalReached(rl::GoalDistance(achieved_goal, desired_goal, kGoalDim));
}

std::array<double, 3> Mat2Euler(const double* mat) {
  // gym rotations.mat2euler: R[row][col] = mat[3 * row + col].
  constexpr double kEps = 4.0 * 2.220446049250313e-16;
  auto r = [mat](int row, int col) { return mat[3 * row + col]; };
  const double cy = std::sqrt(r(2, 2) * r(2, 2) + r(1, 2) * r(1, 2));
  if (cy > kEps) {
    return {-std::atan2(r(1, 2), r(2, 2)), -std::atan2(-r(0, 2), cy),
            -std::atan2(r(0, 1), r(0, 0))};
  }
  return {0.0, -std::atan2(-r(0, 2), cy), -std::atan2(-r(1, 0), r(1, 1))};
}

// ---------------------------------------------------------------------------------------------
// Construction and one-time setup (docs/tasks.md)
// ---------------------------------------------------------------------------------------------

FetchEnv::FetchEnv(TaskId task, const std::string& model_dir) : params_(GetTaskParams(task)) {
  const std::string path = model_dir + "/" + params_.model_file;
  char error[1000] = "";
  model_ = mj_loadXML(path.c_str(), nullptr, error, sizeof(error));
  if (model_ == nullptr) {
    throw std::runtime_error("cannot load " + path + ": " + error);
  }
  data_ = mj_makeData(model_);
  try {
    grip_site_ = RequireId(model_, mjOBJ_SITE, "robot0:grip");
    target_site_ = RequireId(model_, mjOBJ_SITE, "target0");
    gripper_body_ = RequireId(model_, mjOBJ_BODY, "robot0:gripper_link");
    mocap_id_ = model_->body_mocapid[RequireId(model_, mjOBJ_BODY, "robot0:mocap")];
    int r = RequireId(model_, mjOBJ_JOINT, "robot0:r_gripper_finger_joint");
    int l = RequireId(model_, mjOBJ_JOINT, "robot0:l_gripper_finger_joint");
    r_finger_qpos_ = model_->jnt_qposadr[r];
    l_finger_qpos_ = model_->jnt_qposadr[l];
    r_finger_dof_ = model_->jnt_dofadr[r];
    l_finger_dof_ = model_->jnt_dofadr[l];
    if (params_.has_object) {
      object_site_ = RequireId(model_, mjOBJ_SITE, "object0");
      object_qpos_adr_ = model_->jnt_qposadr[RequireId(model_, mjOBJ_JOINT, "object0:joint")];
    }
    if (mocap_id_ < 0) throw std::runtime_error("robot0:mocap is not a mocap body");
  } catch (...) {
    mj_deleteData(data_);
    mj_deleteModel(model_);
    throw;
  }
  jacp_.assign(3 * model_->nv, 0.0);
  jacr_.assign(3 * model_->nv, 0.0);
  observation_.assign(observation_dim(), 0.0);
  Setup();
}

FetchEnv::~FetchEnv() {
  mj_deleteData(data_);
  mj_deleteModel(model_);
}

void FetchEnv::Setup() {
  // 1. initial_qpos: the base pose is in the XML; only the object's free joint is written.
  if (params_.has_object) {
    const double* p = kObjectSettlePos[static_cast<int>(params_.id)];
    const double pose[7] = {p[0], p[1], p[2], 1.0, 0.0, 0.0, 0.0};
    std::copy(pose, pose + 7, data_->qpos + object_qpos_adr_);
  }
  // 2. The weld's relpose is identity in the XML (shared.xml).
  mj_forward(model_, data_);
  // 3. Mocap to the grip site plus the task offset, pointing down.
  const double* grip = data_->site_xpos + 3 * grip_site_;
  double* mocap_pos = data_->mocap_pos + 3 * mocap_id_;
  for (int i = 0; i < 3; ++i) mocap_pos[i] = grip[i] + kGripperTargetOffset[i];
  mocap_pos[2] += params_.gripper_extra_height;
  double* mocap_quat = data_->mocap_quat + 4 * mocap_id_;
  for (int i = 0; i < 4; ++i) mocap_quat[i] = kRotCtrl[i];
  mju_normalize4(mocap_quat);
  // 4. Settle.
  for (int i = 0; i < kSettleSteps * kSubsteps; ++i) mj_step(model_, data_);
  // 5. Record, reading site_xpos as the original does (one substep old).
  for (int i = 0; i < 3; ++i) initial_gripper_xpos_[i] = grip[i];
  if (params_.has_object) height_offset_ = data_->site_xpos[3 * object_site_ + 2];
  // 6. The settled state every reset restores (v4 semantics).
  initial_time_ = data_->time;
  initial_qpos_.assign(data_->qpos, data_->qpos + model_->nq);
  initial_qvel_.assign(data_->qvel, data_->qvel + model_->nv);
  if (can_start_grasped()) RecordGraspedState();
}

void FetchEnv::RecordGraspedState() {
  // The HER paper's "single state in which the box is grasped": the block's centre on the grip
  // site, fingers just open around it, then the closing servo holds it while the arm stays put.
  // The settled data is kept aside and put back, so a new env looks exactly as before.
  mjData* settled = mj_copyData(nullptr, model_, data_);
  mj_resetData(model_, data_);
  data_->time = initial_time_;
  std::copy(initial_qpos_.begin(), initial_qpos_.end(), data_->qpos);
  std::copy(initial_qvel_.begin(), initial_qvel_.end(), data_->qvel);
  const std::array<double, 3>& g = initial_gripper_xpos_;
  const double pose[7] = {g[0], g[1], g[2], 1.0, 0.0, 0.0, 0.0};
  std::copy(pose, pose + 7, data_->qpos + object_qpos_adr_);
  data_->qpos[r_finger_qpos_] = kGraspFingerQpos;
  data_->qpos[l_finger_qpos_] = kGraspFingerQpos;
  mj_forward(model_, data_);
  const double close[kActionDim] = {0.0, 0.0, 0.0, -1.0};
  for (int i = 0; i < kGraspSettleSteps; ++i) ApplyAction(close);
  grasped_qpos_.assign(data_->qpos, data_->qpos + model_->nq);
  grasped_qvel_.assign(data_->qvel, data_->qvel + model_->nv);
  mj_copyData(data_, model_, settled);
  mj_deleteData(settled);
}

// ---------------------------------------------------------------------------------------------
// Reset (docs/tasks.md)
// ---------------------------------------------------------------------------------------------

void FetchEnv::Reset(uint64_t seed, bool grasped) {
  if (grasped && !can_start_grasped()) {
    throw std::invalid_argument(std::string(params_.name) +
                                " cannot start grasped: it needs an object and free fingers");
  }
  rng_.seed(seed);
  mj_resetData(model_, data_);
  data_->time = initial_time_;
  const std::vector<double>& qpos = grasped ? grasped_qpos_ : initial_qpos_;
  const std::vector<double>& qvel = grasped ? grasped_qvel_ : initial_qvel_;
  std::copy(qpos.begin(), qpos.end(), data_->qpos);
  std::copy(qvel.begin(), qvel.end(), data_->qvel);
  // A grasped start draws the object too, so that its goal is the standard start's goal.
  if (params_.has_object) SampleObject(!grasped);
  started_grasped_ = grasped;
  mj_forward(model_, data_);
  SampleGoal();
  elapsed_steps_ = 0;
  has_reset_ = true;
  ComputeObservation();
}

void FetchEnv::SampleObject(bool place) {
  std::uniform_real_distribution<double> offset(-params_.obj_range, params_.obj_range);
  const double x0 = initial_gripper_xpos_[0], y0 = initial_gripper_xpos_[1];
  double x = x0, y = y0;
  while (std::hypot(x - x0, y - y0) < kMinObjectGripperDistance) {
    x = x0 + offset(rng_);
    y = y0 + offset(rng_);
  }
  if (!place) return;
  data_->qpos[object_qpos_adr_] = x;
  data_->qpos[object_qpos_adr_ + 1] = y;
}

void FetchEnv::SampleGoal() {
  std::uniform_real_distribution<double> offset(-params_.target_range, params_.target_range);
  for (int i = 0; i < 3; ++i) desired_goal_[i] = initial_gripper_xpos_[i] + offset(rng_);
  if (params_.has_object) {
    for (int i = 0; i < 3; ++i) desired_goal_[i] += params_.target_offset[i];
    desired_goal_[2] = height_offset_;
    if (params_.target_in_the_air) {
      std::uniform_real_distribution<double> unit(0.0, 1.0);
      if (unit(rng_) < kAirGoalProbability) {
        std::uniform_real_distribution<double> height(0.0, kAirGoalMaxHeight);
        desired_goal_[2] += height(rng_);
      }
    }
  }
  PlaceTargetSite();
}

void FetchEnv::PlaceTargetSite() {
  // _render_callback: the site's body is static and unrotated, so a local offset suffices.
  const int body = model_->site_bodyid[target_site_];
  for (int i = 0; i < 3; ++i) {
    model_->site_pos[3 * target_site_ + i] = desired_goal_[i] - model_->body_pos[3 * body + i];
  }
}

// ---------------------------------------------------------------------------------------------
// Step (docs/tasks.md, "Action")
// ---------------------------------------------------------------------------------------------

void FetchEnv::ApplyAction(const double* a) {
  // ctrl_set_action: position servos get q + a3 (PickAndPlace only has actuators).
  const double gripper_ctrl = params_.block_gripper ? 0.0 : a[3];
  for (int i = 0; i < model_->nu; ++i) {
    const int joint = model_->actuator_trnid[2 * i];
    data_->ctrl[i] = gripper_ctrl;
    if (model_->actuator_biastype[i] != mjBIAS_NONE) {
      data_->ctrl[i] += data_->qpos[model_->jnt_qposadr[joint]];
    }
  }
  // mocap_set_action: re-anchor to the gripper's current pose, then add the deltas.
  double* mocap_pos = data_->mocap_pos + 3 * mocap_id_;
  double* mocap_quat = data_->mocap_quat + 4 * mocap_id_;
  for (int i = 0; i < 3; ++i) {
    mocap_pos[i] = data_->xpos[3 * gripper_body_ + i] + kPosCtrlScale * a[i];
  }
  for (int i = 0; i < 4; ++i) mocap_quat[i] = data_->xquat[4 * gripper_body_ + i] + kRotCtrl[i];
  for (int i = 0; i < kSubsteps; ++i) mj_step(model_, data_);
}

StepResult FetchEnv::Step(const double* action) {
  if (!has_reset_) throw std::logic_error("FetchEnv::Step called before Reset");
  double a[kActionDim];
  for (int i = 0; i < kActionDim; ++i) {
    if (!std::isfinite(action[i])) {
      throw std::invalid_argument("FetchEnv::Step: action is not finite");
    }
    a[i] = std::clamp(action[i], -1.0, 1.0);
  }
  ApplyAction(a);
  // _step_callback: blocked fingers snap back to 0 (qvel untouched).
  if (params_.block_gripper) {
    data_->qpos[r_finger_qpos_] = 0.0;
    data_->qpos[l_finger_qpos_] = 0.0;
    mj_forward(model_, data_);
  }
  ++elapsed_steps_;
  ComputeObservation();
  StepResult result;
  result.reward = ComputeReward(achieved_goal_.data(), desired_goal_.data());
  result.success = IsSuccess(achieved_goal_.data(), desired_goal_.data());
  result.truncated = elapsed_steps_ >= kMaxEpisodeSteps;
  return result;
}

// ---------------------------------------------------------------------------------------------
// Observation (docs/tasks.md, "Observation")
// ---------------------------------------------------------------------------------------------

void FetchEnv::ComputeObservation() {
  const double dt = model_->opt.timestep * kSubsteps;
  const double* grip_pos = data_->site_xpos + 3 * grip_site_;
  double grip_velp[3];
  mj_jacSite(model_, data_, jacp_.data(), nullptr, grip_site_);
  JacTimesQvel(model_, data_, jacp_.data(), dt, grip_velp);
  const double gripper_state[2] = {data_->qpos[r_finger_qpos_], data_->qpos[l_finger_qpos_]};
  const double gripper_vel[2] = {data_->qvel[r_finger_dof_] * dt, data_->qvel[l_finger_dof_] * dt};

  double* out = observation_.data();
  auto put = [&out](const double* v, int n) { out = std::copy(v, v + n, out); };
  put(grip_pos, 3);
  if (params_.has_object) {
    const double* object_pos = data_->site_xpos + 3 * object_site_;
    double rel_pos[3], velp[3], velr[3];
    for (int i = 0; i < 3; ++i) rel_pos[i] = object_pos[i] - grip_pos[i];
    const std::array<double, 3> rot = Mat2Euler(data_->site_xmat + 9 * object_site_);
    mj_jacSite(model_, data_, jacp_.data(), jacr_.data(), object_site_);
    JacTimesQvel(model_, data_, jacp_.data(), dt, velp);
    JacTimesQvel(model_, data_, jacr_.data(), dt, velr);
    for (int i = 0; i < 3; ++i) velp[i] -= grip_velp[i];
    put(object_pos, 3);
    put(rel_pos, 3);
    put(gripper_state, 2);
    put(rot.data(), 3);
    put(velp, 3);
    put(velr, 3);
    std::copy(object_pos, object_pos + 3, achieved_goal_.begin());
  } else {
    put(gripper_state, 2);
    std::copy(grip_pos, grip_pos + 3, achieved_goal_.begin());
  }
  put(grip_velp, 3);
  put(gripper_vel, 2);
}

// ---------------------------------------------------------------------------------------------
// Accessors and rendering state
// ---------------------------------------------------------------------------------------------

double FetchEnv::sim_time() const { return data_->time; }

int FetchEnv::nq() const { return model_->nq; }

void FetchEnv::GetQpos(double* qpos) const { std::copy(data_->qpos, data_->qpos + nq(), qpos); }

void FetchEnv::SetRenderState(const double* qpos, const double* desired_goal) {
  std::copy(qpos, qpos + nq(), data_->qpos);
  std::copy(desired_goal, desired_goal + kGoalDim, desired_goal_.begin());
  PlaceTargetSite();
  mj_forward(model_, data_);
}

std::array<double, 2> FetchEnv::finger_qpos() const {
  return {data_->qpos[r_finger_qpos_], data_->qpos[l_finger_qpos_]};
}

}  // namespace bdrl::sim
