#include "agent_service/env_adapters.h"

#include <algorithm>
#include <stdexcept>

#include "rl/goal_reward.h"
#include "rl/task_dims.h"

namespace bdrl::agent {

sim::TaskId RequireTask(const std::string& name) {
  const auto task = sim::ParseTask(name);
  if (!task) throw ConfigError("bad value for key 'task': unknown task '" + name + "'");
  return *task;
}
namespace {

// The sizes every Fetch task shares with FetchEnv; the observation length is checked per task
// by the sim tests.
static_assert(rl::FindTaskDims("FetchPush")->goal_dim == sim::kGoalDim &&
              rl::FindTaskDims("FetchPush")->action_dim == sim::kActionDim &&
              rl::FindTaskDims("FetchPush")->max_steps == sim::kMaxEpisodeSteps);

VectorEnvSpec SpecOf(sim::TaskId task, int num_envs) {
  const sim::TaskParams& p = sim::GetTaskParams(task);
  const rl::TaskDims* dims = rl::FindTaskDims(p.name);
  if (dims == nullptr) throw std::logic_error(std::string("no sizes for task ") + p.name);
  VectorEnvSpec spec;
  spec.task = p.name;
  spec.num_envs = num_envs;
  spec.obs_dim = dims->obs_dim;
  spec.goal_dim = dims->goal_dim;
  spec.action_dim = dims->action_dim;
  spec.max_steps = dims->max_steps;
  return spec;
}

}  // namespace

FetchVectorEnv::FetchVectorEnv(sim::TaskId task, int num_envs)
    : spec_(SpecOf(task, num_envs)), rewards_(static_cast<size_t>(num_envs), 0.0) {
  for (int i = 0; i < num_envs; ++i) envs_.push_back(std::make_unique<sim::FetchEnv>(task));
}

void FetchVectorEnv::Reset(const std::vector<int64_t>& seeds, bool, int64_t,
                           const std::vector<uint8_t>& grasped) {
  for (size_t i = 0; i < envs_.size(); ++i) {
    envs_[i]->Reset(static_cast<uint64_t>(seeds[i]), !grasped.empty() && grasped[i] != 0);
    rewards_[i] = 0.0;
  }
}

void FetchVectorEnv::Step(const double* actions) {
  for (size_t i = 0; i < envs_.size(); ++i) {
    rewards_[i] = envs_[i]->Step(actions + i * sim::kActionDim).reward;
  }
}

DenseRewardEnv::DenseRewardEnv(VectorEnv& env)
    : env_(env), rewards_(static_cast<size_t>(env.spec().num_envs), 0.0) {}

void DenseRewardEnv::Reset(const std::vector<int64_t>& seeds, bool record, int64_t episode,
                           const std::vector<uint8_t>& grasped) {
  env_.Reset(seeds, record, episode, grasped);
  std::fill(rewards_.begin(), rewards_.end(), 0.0);
}

void DenseRewardEnv::Step(const double* actions) {
  env_.Step(actions);
  const int goal_dim = env_.spec().goal_dim;
  for (size_t i = 0; i < rewards_.size(); ++i) {
    const int e = static_cast<int>(i);
    rewards_[i] = -rl::GoalDistance(env_.achieved_goal(e), env_.desired_goal(e), goal_dim);
  }
}

bool FetchVectorEnv::success(int i) const {
  const auto& env = *envs_[static_cast<size_t>(i)];
  return sim::IsSuccess(env.achieved_goal().data(), env.desired_goal().data());
}

LcmVectorEnv::LcmVectorEnv(LcmBus& bus, const std::string& run_id, sim::TaskId task,
                           const std::vector<int>& env_ids, sim::SimClientOptions options)
    : spec_(SpecOf(task, static_cast<int>(env_ids.size()))),
      client_(bus, run_id, env_ids, options) {}

void LcmVectorEnv::Check() const {
  client_.CheckOk();
  for (int i = 0; i < client_.num_envs(); ++i) {
    const auto& obs = client_.observation(i);
    if (obs.task != spec_.task || obs.obs_dim != spec_.obs_dim) {
      throw std::runtime_error("env " + std::to_string(obs.env_id) + " is served as " + obs.task +
                               ", but this run trains " + spec_.task);
    }
  }
}

void LcmVectorEnv::Reset(const std::vector<int64_t>& seeds, bool record, int64_t episode,
                         const std::vector<uint8_t>& grasped) {
  client_.Reset(seeds, record, episode, grasped);
  Check();
}

void LcmVectorEnv::Step(const double* actions) {
  client_.Step(actions, uncertainty_.empty() ? nullptr : uncertainty_.data(),
               source_.empty() ? nullptr : source_.data());
  uncertainty_.clear();
  source_.clear();
  // The agent resets every env before stepping it, so "send RESET first" means the bdrl-sim
  // serving the env has lost the episode: it was restarted.
  std::string lost;
  for (int i = 0; i < client_.num_envs(); ++i) {
    const auto& obs = client_.observation(i);
    if (obs.status != sim_observation_t::STATUS_NOT_RESET) continue;
    lost += (lost.empty() ? "" : ", ") + std::to_string(obs.env_id);
  }
  if (!lost.empty()) {
    throw EpisodesLostError("bdrl-sim holds no episode for env(s) " + lost +
                            " (a restarted bdrl-sim)");
  }
  Check();
}

}  // namespace bdrl::agent
