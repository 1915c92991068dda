#include "agent_service/algorithms/ppo.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "agent_service/algorithms/actor_critic.h"
#include "common/nn/init.h"

namespace bdrl::agent {
namespace {

constexpr float kHalfLogTwoPi = 0.91893853320467274178f;

nn::MlpConfig TanhMlp(int in, const std::vector<int>& hidden, int out) {
  return {LayerSizes(in, hidden, out), nn::Activation::kTanh, nn::Activation::kIdentity, 0.0f};
}

}  // namespace

void ComputeGae(const float* rewards, const float* values, const float* last_values, int T, int N,
                float gamma, float lambda, float* advantages, float* returns, const uint8_t* cut) {
  for (int i = 0; i < N; ++i) {
    float gae = 0.0f;
    for (int t = T - 1; t >= 0; --t) {
      const int row = t * N + i;
      if (cut != nullptr && cut[row] != 0) {
        // V-trace with rho_t = c_t = 0: v_t = V(s_t), so A_t = 0, the value target is V itself
        // and the trace of the steps before stops here (Espeholt et al. 2018, Eq. 1).
        gae = 0.0f;
        advantages[row] = 0.0f;
        returns[row] = values[row];
        continue;
      }
      // No terminals: the last step bootstraps from V(s_T) (truncation).
      const float next_value = t == T - 1 ? last_values[i] : values[row + N];
      const float delta = rewards[row] + gamma * next_value - values[row];  // GAE Eq. 12
      gae = delta + gamma * lambda * gae;                                   // GAE Eq. 16
      advantages[row] = gae;
      returns[row] = gae + values[row];
    }
  }
}

Ppo::Ppo(int input_dim, int action_dim, PpoConfig config, uint64_t seed)
    : input_dim_(input_dim),
      action_dim_(action_dim),
      config_(std::move(config)),
      rng_(seed),
      actor_(TanhMlp(input_dim, config_.hidden, action_dim)),
      critic_(TanhMlp(input_dim, config_.hidden, 1)),
      log_std_(nn::Matrix::Constant(1, action_dim, config_.log_std_init)),
      log_std_grad_(nn::Matrix::Zero(1, action_dim)) {
  if (input_dim < 1 || action_dim < 1) throw std::invalid_argument("Ppo: empty input or action");
  if (config_.minibatch_size < 1 || config_.num_epochs < 1 || config_.rollout_batches < 1) {
    throw std::invalid_argument("Ppo: minibatch_size, num_epochs and rollout_batches must be >= 1");
  }
  if (config_.foreign_actions != "exclude" && config_.foreign_actions != "surrogate" &&
      config_.foreign_actions != "trace_cut") {
    throw std::invalid_argument("Ppo: foreign_actions must be exclude, surrogate or trace_cut");
  }
  exclude_foreign_ = config_.foreign_actions != "surrogate";
  cut_traces_ = config_.foreign_actions == "trace_cut";
  // Orthogonal init, gain sqrt(2) for hidden layers, 0.01 policy head, 1.0 value head (14).
  nn::InitOrthogonal(actor_, std::sqrt(2.0f), 0.01f, rng_);
  nn::InitOrthogonal(critic_, std::sqrt(2.0f), 1.0f, rng_);
  params_ = actor_.parameters("actor.");
  for (const nn::Parameter& p : critic_.parameters("critic.")) params_.push_back(p);
  params_.push_back({"log_std", &log_std_, &log_std_grad_});
  nn::AdamConfig adam;
  adam.lr = config_.lr;
  adam.eps = 1e-5f;  // SB3 / CleanRL PPO
  adam_ = std::make_unique<nn::Adam>(params_, adam);
}

void Ppo::LogProbs(const nn::ConstMatrixRef& mu, const float* actions, int n,
                   float* log_probs) const {
  const nn::ConstMatrixMap a(actions, n, action_dim_);
  for (int i = 0; i < n; ++i) {
    float lp = 0.0f;
    for (int k = 0; k < action_dim_; ++k) {
      const float z = (a(i, k) - mu(i, k)) * std::exp(-log_std_(0, k));
      lp += -0.5f * z * z - log_std_(0, k) - kHalfLogTwoPi;
    }
    log_probs[i] = lp;
  }
}

void Ppo::Act(const float* inputs, int n, bool explore, float* actions, float* log_probs,
              float* values) {
  const nn::ConstMatrixMap x(inputs, n, input_dim_);
  const nn::ConstMatrixMap mu = actor_.Forward(x);
  nn::MatrixMap a(actions, n, action_dim_);
  a = mu;
  if (explore) {
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < action_dim_; ++k) {
        a(i, k) += std::exp(log_std_(0, k)) * static_cast<float>(nn::StandardNormal(rng_));
      }
    }
  }
  LogProbs(mu, actions, n, log_probs);
  nn::MatrixMap(values, n, 1) = critic_.Forward(x);
}

void Ppo::Evaluate(const float* inputs, const float* actions, int n, float* log_probs,
                   float* values) {
  const nn::ConstMatrixMap x(inputs, n, input_dim_);
  LogProbs(actor_.Forward(x), actions, n, log_probs);
  nn::MatrixMap(values, n, 1) = critic_.Forward(x);
}

void Ppo::Update(const Rollout& r) {
  const int n = r.num_steps * r.num_envs;
  if (n < 1 || r.inputs.size() != static_cast<size_t>(n * input_dim_) ||
      r.actions.size() != static_cast<size_t>(n * action_dim_) ||
      r.log_probs.size() != static_cast<size_t>(n) || r.values.size() != static_cast<size_t>(n) ||
      r.rewards.size() != static_cast<size_t>(n) ||
      r.last_values.size() != static_cast<size_t>(r.num_envs)) {
    throw std::invalid_argument("Ppo::Update: rollout sizes do not match T x N");
  }
  advantages_.resize(static_cast<size_t>(n));
  returns_.resize(static_cast<size_t>(n));
  ComputeGae(r.rewards.data(), r.values.data(), r.last_values.data(), r.num_steps, r.num_envs,
             config_.gamma, config_.gae_lambda, advantages_.data(), returns_.data(),
             cut_traces_ && !r.foreign.empty() ? r.foreign.data() : nullptr);
  order_.resize(static_cast<size_t>(n));
  // Reported: means over all minibatches of all epochs (as SB3 logs them).
  TrainStats sum;
  int minibatches = 0;
  for (int epoch = 0; epoch < config_.num_epochs; ++epoch) {
    std::iota(order_.begin(), order_.end(), 0);
    for (int i = n - 1; i > 0; --i) {  // Fisher-Yates with our own draws (deterministic)
      std::swap(order_[static_cast<size_t>(i)],
                order_[static_cast<size_t>(rng_() % static_cast<uint64_t>(i + 1))]);
    }
    for (int start = 0; start < n; start += config_.minibatch_size) {
      UpdateMinibatch(r, &order_[static_cast<size_t>(start)],
                      std::min(config_.minibatch_size, n - start));
      sum.actor_loss += stats_.actor_loss;
      sum.critic_loss += stats_.critic_loss;
      sum.mean_q += stats_.mean_q;
      sum.entropy += stats_.entropy;
      ++minibatches;
    }
  }
  const double inv = 1.0 / minibatches;
  stats_.actor_loss = sum.actor_loss * inv;
  stats_.critic_loss = sum.critic_loss * inv;
  stats_.mean_q = sum.mean_q * inv;
  stats_.entropy = sum.entropy * inv;
}

void Ppo::UpdateMinibatch(const Rollout& r, const int* rows, int m) {
  // Views of grow-only workspaces: minibatches of any size m do not reallocate.
  nn::MatrixMap inputs = inputs_ws_.View(m, input_dim_);
  nn::MatrixMap actions = actions_ws_.View(m, action_dim_);
  nn::MatrixMap adv = adv_ws_.View(m, 1);
  for (int j = 0; j < m; ++j) {
    const auto row = static_cast<size_t>(rows[j]);
    inputs.row(j) =
        nn::ConstMatrixMap(&r.inputs[row * static_cast<size_t>(input_dim_)], 1, input_dim_);
    actions.row(j) =
        nn::ConstMatrixMap(&r.actions[row * static_cast<size_t>(action_dim_)], 1, action_dim_);
    adv(j, 0) = advantages_[row];
  }
  // The rows the surrogate uses: all, or without the foreign ones (ppo.foreign_actions).
  nn::MatrixMap use = use_ws_.View(m, 1);
  int used = m;
  if (exclude_foreign_ && !r.foreign.empty()) {
    used = 0;
    for (int j = 0; j < m; ++j) {
      use(j, 0) = r.foreign[static_cast<size_t>(rows[j])] != 0 ? 0.0f : 1.0f;
      used += r.foreign[static_cast<size_t>(rows[j])] != 0 ? 0 : 1;
    }
  } else {
    use.setOnes();
  }
  if (config_.normalize_advantage && used == m && m > 1) {  // per minibatch (unbiased std, SB3)
    const float mean = adv.mean();
    const float std = std::sqrt((adv.array() - mean).square().sum() / static_cast<float>(m - 1));
    adv = (adv.array() - mean) / (std + 1e-8f);
  } else if (config_.normalize_advantage && used > 1) {  // over the rows the surrogate uses
    const float mean = (adv.array() * use.array()).sum() / static_cast<float>(used);
    const float std = std::sqrt(((adv.array() - mean).square() * use.array()).sum() /
                                static_cast<float>(used - 1));
    adv = (adv.array() - mean) / (std + 1e-8f) * use.array();
  } else if (used < m) {
    adv = adv.array() * use.array();
  }
  stats_.actor_loss = PolicyLossAndGrads(r, rows, inputs, actions, adv, used);
  stats_.critic_loss = ValueLossAndGrads(r, rows, inputs);
  nn::ClipGradNorm(params_, config_.max_grad_norm);
  adam_->Step();
  ++stats_.updates;
  stats_.entropy = log_std_.sum() + static_cast<float>(action_dim_) * (0.5f + kHalfLogTwoPi);
}

double Ppo::PolicyLossAndGrads(const Rollout& r, const int* rows, const nn::ConstMatrixRef& inputs,
                               const nn::ConstMatrixRef& actions, const nn::ConstMatrixRef& adv,
                               int used) {
  // Clipped surrogate (Eq. 7): dL/dlog pi = -A ratio / m where the unclipped term is the min.
  const int m = static_cast<int>(inputs.rows());
  const nn::ConstMatrixMap mu = actor_.Forward(inputs);
  nn::MatrixMap log_prob = log_prob_ws_.View(m, 1);
  LogProbs(mu, actions.data(), m, log_prob.data());
  nn::MatrixMap grad_mu = grad_mu_ws_.View(m, action_dim_);
  log_std_grad_.setConstant(-config_.ent_coef);  // d(-c_H H)/dlog_std, H = sum log_std + c
  // Excluded rows carry A = 0, so they add nothing; the mean is over the used rows.
  const float inv_m = 1.0f / static_cast<float>(std::max(used, 1));
  double loss = 0.0;
  for (int j = 0; j < m; ++j) {
    const float ratio = std::exp(log_prob(j, 0) - r.log_probs[static_cast<size_t>(rows[j])]);
    const float unclipped = ratio * adv(j, 0);
    const float clipped =
        std::clamp(ratio, 1.0f - config_.clip_range, 1.0f + config_.clip_range) * adv(j, 0);
    loss -= std::min(unclipped, clipped);
    const float g_lp = unclipped <= clipped ? -adv(j, 0) * ratio * inv_m : 0.0f;
    for (int k = 0; k < action_dim_; ++k) {
      const float inv_std = std::exp(-log_std_(0, k));
      const float z = (actions(j, k) - mu(j, k)) * inv_std;
      grad_mu(j, k) = g_lp * z * inv_std;            // dlog N / dmu = z / std
      log_std_grad_(0, k) += g_lp * (z * z - 1.0f);  // dlog N / dlog_std = z^2 - 1
    }
  }
  actor_.Backward(grad_mu);
  return loss * static_cast<double>(inv_m);
}

double Ppo::ValueLossAndGrads(const Rollout& r, const int* rows, const nn::ConstMatrixRef& inputs) {
  // c_V mean (V - R)^2, or the max with the clipped V around V_old (baselines PPO2 / CleanRL).
  const int m = static_cast<int>(inputs.rows());
  const nn::ConstMatrixMap v = critic_.Forward(inputs);
  nn::MatrixMap grad_v = grad_v_ws_.View(m, 1);
  const float c = config_.clip_range_vf;
  // trace_cut: foreign rows have no value target of their own (V-trace, rho = 0).
  const bool skip_foreign = cut_traces_ && !r.foreign.empty();
  int used = 0;
  for (int j = 0; j < m && skip_foreign; ++j) used += r.foreign[static_cast<size_t>(rows[j])] == 0;
  if (!skip_foreign) used = m;
  const int denom = std::max(used, 1);
  double loss = 0.0;
  for (int j = 0; j < m; ++j) {
    const auto row = static_cast<size_t>(rows[j]);
    if (skip_foreign && r.foreign[row] != 0) {
      grad_v(j, 0) = 0.0f;
      continue;
    }
    const float err = v(j, 0) - returns_[row];
    float sq = err * err, grad = err;
    if (c > 0.0f) {
      const float v_old = r.values[row];
      const float err_clipped = v_old + std::clamp(v(j, 0) - v_old, -c, c) - returns_[row];
      if (err_clipped * err_clipped > sq) {
        sq = err_clipped * err_clipped;
        grad = std::fabs(v(j, 0) - v_old) < c ? err_clipped : 0.0f;
      }
    }
    loss += sq;
    grad_v(j, 0) = config_.vf_coef * 2.0f * grad / static_cast<float>(denom);
  }
  stats_.mean_q = v.mean();
  critic_.Backward(grad_v);
  return loss / denom;
}

std::vector<nn::NamedTensor> Ppo::State() {
  std::vector<nn::NamedTensor> state = {nn::NamedTensor::Int64("updates", &stats_.updates)};
  const std::vector<nn::NamedTensor> values = nn::ValuesOf(params_);
  state.insert(state.end(), values.begin(), values.end());
  const std::vector<nn::NamedTensor> adam = adam_->state("adam.");
  state.insert(state.end(), adam.begin(), adam.end());
  return state;
}

}  // namespace bdrl::agent
