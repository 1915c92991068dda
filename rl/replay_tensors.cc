#include "rl/replay_tensors.h"

namespace bdrl::rl {

void ReplayTensors::Resize(int episodes, const EpisodeReplayBuffer& b) {
  obs.resize(episodes, (b.num_steps() + 1) * b.obs_dim());
  achieved.resize(episodes, (b.num_steps() + 1) * b.goal_dim());
  goal.resize(episodes, b.goal_dim());
  action.resize(episodes, b.num_steps() * b.action_dim());
  if (b.has_bonus()) {
    bonus.resize(episodes, b.num_steps());
  } else {
    bonus = nn::Matrix();
  }
}

void ReplayTensors::Fill(const EpisodeReplayBuffer& b) {
  Resize(b.num_episodes(), b);
  for (int i = 0; i < b.num_episodes(); ++i) {
    const Episode e = b.GetEpisode(i);
    obs.row(i) = nn::ConstMatrixMap(e.obs.data(), 1, obs.cols());
    achieved.row(i) = nn::ConstMatrixMap(e.achieved.data(), 1, achieved.cols());
    goal.row(i) = nn::ConstMatrixMap(e.goal.data(), 1, goal.cols());
    action.row(i) = nn::ConstMatrixMap(e.action.data(), 1, action.cols());
    if (b.has_bonus()) bonus.row(i) = nn::ConstMatrixMap(e.bonus.data(), 1, bonus.cols());
  }
}

void ReplayTensors::StoreInto(EpisodeReplayBuffer* b) const {
  b->Clear();
  Episode e;
  e.num_steps = b->num_steps();
  const auto row = [](const nn::Matrix& m, nn::Index r) {
    // Row-major storage: a row is contiguous.
    return std::vector<float>(m.row(r).data(), m.row(r).data() + m.cols());
  };
  for (nn::Index i = 0; i < obs.rows(); ++i) {
    e.obs = row(obs, i);
    e.achieved = row(achieved, i);
    e.goal = row(goal, i);
    e.action = row(action, i);
    if (bonus.rows() == obs.rows() && bonus.cols() > 0) e.bonus = row(bonus, i);
    b->Store(e);
  }
}

void ReplayTensors::Release() {
  obs = nn::Matrix();
  achieved = nn::Matrix();
  goal = nn::Matrix();
  action = nn::Matrix();
  bonus = nn::Matrix();
}

void ReplayTensors::Append(std::vector<nn::NamedTensor>* tensors, const std::string& prefix) {
  tensors->push_back({prefix + "obs", &obs});
  tensors->push_back({prefix + "achieved", &achieved});
  tensors->push_back({prefix + "goal", &goal});
  tensors->push_back({prefix + "action", &action});
  if (bonus.cols() > 0) tensors->push_back({prefix + "bonus", &bonus});
}

}  // namespace bdrl::rl
