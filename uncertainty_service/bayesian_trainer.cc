#include "uncertainty_service/bayesian_trainer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "common/nn/loss.h"
#include "common/nn/serialize.h"

namespace bdrl::uncertainty {

using nn::ConstMatrixMap;
using nn::ConstMatrixRef;
using nn::Index;
using nn::MatrixMap;

BayesianTrainer::BayesianTrainer(BayesianNetwork& net, int obs_dim, int goal_dim,
                                 const BayesianTrainerConfig& config, uint64_t seed)
    : net_(net),
      config_(config),
      future_p_(config.her_k > 0 ? 1.0 - 1.0 / (1.0 + config.her_k) : 0.0),
      replay_(config.buffer_transitions, config.max_steps, obs_dim, goal_dim,
              net.config().action_dim, net.config().gamma),
      obs_norm_(obs_dim),
      goal_norm_(goal_dim),
      rng_(seed * 0x9E3779B97F4A7C15ull + 29),
      adam_(net.parameters(), nn::AdamConfig{config.lr, 0.9f, 0.999f, 1e-8f, config.weight_decay}),
      policy_targets_(obs_dim, goal_dim, net.config().action_dim) {
  if (obs_dim + goal_dim != net.config().state_dim) {
    throw std::invalid_argument("BayesianTrainer: obs_dim + goal_dim != state_dim");
  }
  replay_.set_energy_priority(config.energy_priority);
  if (config.batch_size < 1) throw std::invalid_argument("BayesianTrainer: batch_size < 1");
}

int BayesianTrainer::RollBack(int64_t episodes, int k) {
  const int dropped = std::clamp(k, 0, replay_.num_episodes());
  replay_.buffer().DropNewest(dropped);
  episodes_ = episodes;
  return dropped;
}

void BayesianTrainer::AddEpisode(const rl::Episode& e) {
  replay_.Store(e);
  // As the agent: the normalisers learn from a relabelled sample of the episode.
  replay_.RelabelledInputs(e, future_p_, rng_, &scratch_obs_, &scratch_goal_);
  obs_norm_.Update(scratch_obs_.data(), e.num_steps);
  goal_norm_.Update(scratch_goal_.data(), e.num_steps);
  obs_norm_.Recompute();
  goal_norm_.Recompute();
  ++episodes_;
}

void BayesianTrainer::NormalizeInputs(const float* obs, const float* goal, const float* prev_action,
                                      int n, float* x) const {
  const int od = obs_norm_.dim(), gd = goal_norm_.dim(), k = net_.action_dim();
  const int in = od + gd + k;
  for (int i = 0; i < n; ++i) {
    obs_norm_.Normalize(obs + i * od, 1, x + i * in);
    goal_norm_.Normalize(goal + i * gd, 1, x + i * in + od);
    std::copy(prev_action + i * k, prev_action + (i + 1) * k, x + i * in + od + gd);
  }
}

std::vector<nn::NamedTensor> BayesianTrainer::State(const std::vector<nn::TensorInfo>* file) {
  obs_norm_state_ = nn::DoubleBits(obs_norm_.State());
  goal_norm_state_ = nn::DoubleBits(goal_norm_.State());
  episodes_state_ = episodes_;
  updates_state_ = updates_;
  rng_state_ = nn::RngState(rng_);
  std::vector<nn::NamedTensor> state = {
      nn::NamedTensor::Uint64("trainer.obs_normalizer", &obs_norm_state_),
      nn::NamedTensor::Uint64("trainer.goal_normalizer", &goal_norm_state_),
      nn::NamedTensor::Int64("trainer.episodes", &episodes_state_),
      nn::NamedTensor::Int64("trainer.updates", &updates_state_)};
  for (const nn::NamedTensor& t : adam_.state("trainer.adam.")) state.push_back(t);
  if (file == nullptr) {
    replay_state_.Fill(replay_.buffer());
  } else {
    // A file without the replay has another layout, which LoadTensors then rejects.
    const nn::TensorInfo* rows = nn::FindTensor(*file, "trainer.replay.obs");
    replay_state_.Resize(rows != nullptr ? static_cast<int>(rows->shape.at(0)) : 0,
                         replay_.buffer());
  }
  state.push_back(nn::NamedTensor::Uint64("trainer.rng", &rng_state_));
  replay_state_.Append(&state, "trainer.replay.");
  return state;
}

void BayesianTrainer::LoadedState() {
  const std::vector<double> obs_state = nn::DoublesFromBits(obs_norm_state_);
  const std::vector<double> goal_state = nn::DoublesFromBits(goal_norm_state_);
  nn::Rng rng;
  nn::SetRngState(rng_state_, &rng);
  obs_norm_.SetState(obs_state);
  goal_norm_.SetState(goal_state);
  episodes_ = episodes_state_;
  updates_ = updates_state_;
  rng_ = rng;
  replay_state_.StoreInto(&replay_.buffer());
  replay_state_.Release();
}

TrainStats BayesianTrainer::Update() {
  const int b = config_.batch_size;
  replay_.Sample(b, future_p_, rng_, &batch_);
  MatrixMap x = x_.View(b, net_.input_dim());
  NormalizeInputs(batch_.obs.data(), batch_.goal.data(), batch_.prev_action.data(), b, x.data());
  // The variants' targets draw nothing: the batches and masks stay those of the default.
  const float* return_target = nullptr;
  const float* action_target = nullptr;
  const bool ready = policy_targets_.ready();
  if (config_.critic_return_target && ready) {
    bootstrapped_.resize(static_cast<size_t>(b));
    policy_targets_.BootstrappedTargets(batch_.next_obs.data(), batch_.goal.data(),
                                        batch_.reward.data(), b, bootstrapped_.data());
    return_target = bootstrapped_.data();
  }
  if (config_.policy_action_target && ready) {
    policy_actions_.resize(static_cast<size_t>(b) * static_cast<size_t>(net_.action_dim()));
    policy_targets_.PolicyActions(batch_.obs.data(), batch_.goal.data(), b, policy_actions_.data());
    action_target = policy_actions_.data();
  }
  TrainStats stats = UpdateOnBatch(x, ConstMatrixMap(batch_.action.data(), b, net_.action_dim()),
                                   batch_.return_to_go.data(), return_target, action_target);
  stats.return_fallback = config_.critic_return_target && !ready;
  stats.action_fallback = config_.policy_action_target && !ready;
  return stats;
}

TrainStats BayesianTrainer::UpdateOnBatch(const ConstMatrixRef& x, const ConstMatrixRef& action,
                                          const float* return_to_go, const float* return_target,
                                          const float* action_target) {
  const Index b = x.rows(), k = net_.action_dim(), h = net_.feature_dim();
  const BayesianNetworkConfig& nc = net_.config();
  net_.ForwardPolicy(x, rng_);

  // Advantage-style weights toward high-return actions.
  MatrixMap w = weights_.View(b, 1);
  double mean_g = 0.0;
  for (Index i = 0; i < b; ++i) mean_g += return_to_go[i];
  mean_g /= static_cast<double>(b);
  for (Index i = 0; i < b; ++i) {
    w(i, 0) = static_cast<float>(
        std::min(std::exp(config_.beta * (return_to_go[i] - mean_g)), double{config_.w_max}));
  }
  if (action_target != nullptr) w.setOnes();  // the policy's action: every row alike

  // Heteroscedastic NLL in action space; chain rule through tanh(f / delta) and the clamp.
  MatrixMap gmu = grad_mu_.View(b, k), glv = grad_log_var_.View(b, k);
  TrainStats stats;
  stats.action_loss = action_target != nullptr
                          ? nn::GaussianNllLoss(net_.action(), net_.log_var(),
                                                ConstMatrixMap(action_target, b, k), w, gmu, glv)
                          : nn::GaussianNllLoss(net_.action(), net_.log_var(), action, w, gmu, glv);
  const ConstMatrixMap mu = net_.action();
  const ConstMatrixMap raw = net_.raw_head();
  MatrixMap graw = grad_raw_.View(b, 2 * k);
  graw.leftCols(k) = (gmu.array() * (1.0f - mu.array().square()) / nc.delta).matrix();
  for (Index i = 0; i < b; ++i) {
    for (Index j = 0; j < k; ++j) {
      const float r = raw(i, k + j);
      graw(i, k + j) = (r > nc.log_var_min && r < nc.log_var_max) ? glv(i, j) : 0.0f;
    }
  }

  // Return head on [h, a_t] toward the two-hot G_t (or the bootstrapped y).
  MatrixMap head_in = head_in_.View(b, h + k);
  head_in.leftCols(h) = net_.features();
  head_in.rightCols(k) = action;
  const ConstMatrixMap logits = net_.return_head().Forward(head_in, rng_);
  MatrixMap targets = targets_.View(b, net_.support().num_bins());
  const float* g = return_target != nullptr ? return_target : return_to_go;
  for (Index i = 0; i < b; ++i) net_.support().TwoHot(g[i], &targets(i, 0));
  MatrixMap glogits = grad_logits_.View(b, targets.cols());
  stats.return_loss = nn::SoftmaxCrossEntropy(logits, targets, glogits);

  nn::BackwardOptions with_input;
  with_input.input_grad = true;
  net_.return_head().Backward(glogits, with_input);
  MatrixMap gh = grad_features_.View(b, h);
  gh = net_.return_head().input_grad().leftCols(h);
  net_.action_head().Backward(graw, with_input);
  gh += net_.action_head().input_grad();
  net_.trunk().Backward(gh);
  // Concrete dropout's entropy term, weight 2 / (tau N) with tau = 1 and N the transitions in
  // the replay (Gal, Hron & Kendall 2017, Eq. 3): its pull toward p = 1/2 fades as data grows.
  const double n = std::max(1.0, static_cast<double>(replay_.num_episodes()) * replay_.num_steps());
  net_.trunk().AddDropoutRegulariser(2.0 / n);
  net_.action_head().AddDropoutRegulariser(2.0 / n);
  adam_.Step();
  ++updates_;
  return stats;
}

}  // namespace bdrl::uncertainty
