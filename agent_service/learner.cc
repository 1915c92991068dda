#include "agent_service/learner.h"

#include <stdexcept>
#include <string>

#include "agent_service/off_policy_learner.h"
#include "agent_service/ppo_learner.h"
#include "agent_service/trainer.h"

namespace bdrl::agent {

void NormalizeInputs(const rl::ObservationNormalizer& obs_norm,
                     const rl::ObservationNormalizer& goal_norm, const float* obs,
                     const float* goal, int n, float* inputs) {
  const int od = obs_norm.dim(), gd = goal_norm.dim(), in = od + gd;
  for (int i = 0; i < n; ++i) {
    obs_norm.Normalize(obs + i * od, 1, inputs + i * in);
    goal_norm.Normalize(goal + i * gd, 1, inputs + i * in + od);
  }
}

void StoreEpisode(const rl::Episode& e, double future_p, rl::EpisodeReplayBuffer* replay,
                  LearnerContext& context, std::vector<float>* obs, std::vector<float>* goal) {
  replay->Store(e);
  replay->RelabelledInputs(e, future_p, context.rng, obs, goal);
  context.obs_norm.Update(obs->data(), e.num_steps);
  context.goal_norm.Update(goal->data(), e.num_steps);
}

std::unique_ptr<Learner> MakeLearner(const TrainerConfig& config, const VectorEnv& env,
                                     std::unique_ptr<OffPolicyAlgorithm> off_policy,
                                     std::unique_ptr<OnPolicyAlgorithm> on_policy) {
  if ((off_policy == nullptr) == (on_policy == nullptr)) {
    throw std::invalid_argument("Trainer needs exactly one algorithm");
  }
  const bool ppo = config.algorithm == "ppo";
  if (ppo ? on_policy == nullptr : off_policy == nullptr) {
    throw std::invalid_argument("Trainer: algorithm '" + config.algorithm + "' needs an " +
                                (ppo ? "on" : "off") + "-policy algorithm");
  }
  if (ppo) return std::make_unique<PpoLearner>(config, env, std::move(on_policy));
  return std::make_unique<OffPolicyLearner>(config, env, std::move(off_policy));
}

}  // namespace bdrl::agent
