// VectorEnv over the Fetch tasks: in-process (FetchEnv) or through bdrl-sim over LCM
// (SimClient: sequence numbers, retransmission, SimTimeoutError naming the env id).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "agent_service/vector_env.h"
#include "common/config_schema.h"
#include "common/lcm_bus.h"
#include "sim_service/fetch_env.h"
#include "sim_service/sim_client.h"

namespace bdrl::agent {

// The task of config key `task`; throws ConfigError naming the key for an unknown task.
sim::TaskId RequireTask(const std::string& name);

class FetchVectorEnv : public VectorEnv {
 public:
  FetchVectorEnv(sim::TaskId task, int num_envs);
  const VectorEnvSpec& spec() const override { return spec_; }
  void Reset(const std::vector<int64_t>& seeds, bool record, int64_t episode,
             const std::vector<uint8_t>& grasped) override;
  void Step(const double* actions) override;
  const double* observation(int i) const override { return envs_[i]->observation().data(); }
  const double* achieved_goal(int i) const override { return envs_[i]->achieved_goal().data(); }
  const double* desired_goal(int i) const override { return envs_[i]->desired_goal().data(); }
  double reward(int i) const override { return rewards_[static_cast<size_t>(i)]; }
  bool success(int i) const override;

 private:
  VectorEnvSpec spec_;
  std::vector<std::unique_ptr<sim::FetchEnv>> envs_;
  std::vector<double> rewards_;
};

// reward_type dense: the wrapped env with r = -||ag_{t+1} - g|| instead of the sparse -1/0, for
// the step's reward and for relabelling; success stays ||ag - g|| < 0.05. Proves an algorithm on
// an easy signal (PPO on Reach) before the sparse tasks; the grid never uses it.
class DenseRewardEnv : public VectorEnv {
 public:
  explicit DenseRewardEnv(VectorEnv& env);
  const VectorEnvSpec& spec() const override { return env_.spec(); }
  void Reset(const std::vector<int64_t>& seeds, bool record, int64_t episode,
             const std::vector<uint8_t>& grasped) override;
  void Step(const double* actions) override;
  void SetStepUncertainty(const float* uncertainty) override {
    env_.SetStepUncertainty(uncertainty);
  }
  void SetStepSource(const int8_t* source) override { env_.SetStepSource(source); }
  void SetRecordLabel(int32_t evaluation, int32_t eval_episode, const std::string& algorithm,
                      bool bayes) override {
    env_.SetRecordLabel(evaluation, eval_episode, algorithm, bayes);
  }
  const double* observation(int i) const override { return env_.observation(i); }
  const double* achieved_goal(int i) const override { return env_.achieved_goal(i); }
  const double* desired_goal(int i) const override { return env_.desired_goal(i); }
  double reward(int i) const override { return rewards_[static_cast<size_t>(i)]; }
  bool success(int i) const override { return env_.success(i); }
  rl::RewardFunction reward_function() const override { return rl::FetchDenseReward; }

 private:
  VectorEnv& env_;
  std::vector<double> rewards_;
};

class LcmVectorEnv : public VectorEnv {
 public:
  LcmVectorEnv(LcmBus& bus, const std::string& run_id, sim::TaskId task,
               const std::vector<int>& env_ids, sim::SimClientOptions options);
  const VectorEnvSpec& spec() const override { return spec_; }
  void Reset(const std::vector<int64_t>& seeds, bool record, int64_t episode,
             const std::vector<uint8_t>& grasped) override;
  void Step(const double* actions) override;
  const double* observation(int i) const override {
    return client_.observation(i).observation.data();
  }
  const double* achieved_goal(int i) const override { return client_.observation(i).achieved_goal; }
  const double* desired_goal(int i) const override { return client_.observation(i).desired_goal; }
  double reward(int i) const override { return client_.observation(i).reward; }
  bool success(int i) const override { return client_.observation(i).success; }
  const sim::SimClient& client() const { return client_; }
  void SetStepUncertainty(const float* uncertainty) override {
    uncertainty_.assign(uncertainty, uncertainty + 3 * spec_.num_envs);
  }
  void SetStepSource(const int8_t* source) override {
    source_.assign(source, source + spec_.num_envs);
  }
  void SetRecordLabel(int32_t evaluation, int32_t eval_episode, const std::string& algorithm,
                      bool bayes) override {
    client_.SetRecordLabel(evaluation, eval_episode, algorithm, bayes);
  }

 private:
  std::vector<float> uncertainty_;
  std::vector<int8_t> source_;
  void Check() const;  // an error reply or a wrong task stops the run with the server's reason
  VectorEnvSpec spec_;
  sim::SimClient client_;
};

}  // namespace bdrl::agent
