#include "uncertainty_service/policy_targets.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace bdrl::uncertainty {
namespace {

// rl::ObservationNormalizer's defaults, which the agent's normalisers use.
constexpr double kClipObs = 200.0, kClipRange = 5.0;
constexpr int kMaxLayers = 16, kMaxWidth = 4096;

bool Gaussian(const std::string& algorithm) { return algorithm == "sac" || algorithm == "tqc"; }
int CriticsOf(const std::string& algorithm) { return algorithm == "ddpg" ? 1 : 2; }

template <typename T>
bool AllFinite(const std::vector<T>& v) {
  return std::all_of(v.begin(), v.end(), [](T x) { return std::isfinite(x); });
}

std::string Sizes(const std::vector<int>& sizes) {
  std::string s = "[";
  for (size_t i = 0; i < sizes.size(); ++i) s += (i ? ", " : "") + std::to_string(sizes[i]);
  return s + "]";
}

bool GoodSizes(const std::vector<int>& sizes) {
  return sizes.size() >= 2 && sizes.size() <= kMaxLayers &&
         std::all_of(sizes.begin(), sizes.end(), [](int n) { return n >= 1 && n <= kMaxWidth; });
}

nn::Mlp MakeMlp(const std::vector<int>& sizes, nn::Activation output) {
  return nn::Mlp(nn::MlpConfig{sizes, nn::Activation::kRelu, output, 0.0f});
}

// Copies the next parameters of mlp from *at onward.
void Fill(nn::Mlp& mlp, const std::vector<float>& params, size_t* at) {
  for (const nn::Parameter& p : mlp.parameters()) {
    const auto n = static_cast<size_t>(p.value->size());
    std::copy_n(params.begin() + static_cast<std::ptrdiff_t>(*at), n, p.value->data());
    *at += n;
  }
}

void NormalizeRows(const float* rows, int n, int dim, const std::vector<double>& mean,
                   const std::vector<double>& std, int stride, float* out) {
  for (int r = 0; r < n; ++r) {
    for (int j = 0; j < dim; ++j) {
      const auto k = static_cast<size_t>(j);
      const double x = std::clamp(static_cast<double>(rows[r * dim + j]), -kClipObs, kClipObs);
      out[r * stride + j] =
          static_cast<float>(std::clamp((x - mean[k]) / std[k], -kClipRange, kClipRange));
    }
  }
}

}  // namespace

int64_t MlpParameterCount(const std::vector<int>& sizes) {
  int64_t n = 0;
  for (size_t l = 0; l + 1 < sizes.size(); ++l) {
    n += int64_t{sizes[l]} * sizes[l + 1] + sizes[l + 1];
  }
  return n;
}

PolicyTargets::PolicyTargets(int obs_dim, int goal_dim, int action_dim)
    : obs_dim_(obs_dim), goal_dim_(goal_dim), action_dim_(action_dim) {
  if (obs_dim < 1 || goal_dim < 1 || action_dim < 1) {
    throw std::invalid_argument("PolicyTargets: empty observation, goal or action");
  }
}

SnapshotProblem PolicyTargets::Check(const PolicySnapshot& s, const std::string& run_id,
                                     std::string* error) const {
  const std::string at = "snapshot " + std::to_string(s.counter) + " of run '" + s.run_id + "': ";
  if (!run_id.empty() && s.run_id != run_id) {
    *error = at + "not this service's run '" + run_id + "'";
    return SnapshotProblem::kForeign;
  }
  if (ready_ && s.counter <= snapshot_.counter) {
    *error = at + "not newer than the one held (" + std::to_string(snapshot_.counter) + ")";
    return SnapshotProblem::kStale;
  }
  const auto bad = [&](const std::string& why) {
    *error = at + why;
    return SnapshotProblem::kBadLayout;
  };
  if (s.algorithm != "sac" && s.algorithm != "tqc" && s.algorithm != "td3" &&
      s.algorithm != "ddpg") {
    return bad("algorithm '" + s.algorithm + "' has no action-value target");
  }
  const int in = obs_dim_ + goal_dim_, k = action_dim_;
  const int actor_out = Gaussian(s.algorithm) ? 2 * k : k;
  if (!GoodSizes(s.actor_sizes) || s.actor_sizes.front() != in ||
      s.actor_sizes.back() != actor_out) {
    return bad("actor sizes " + Sizes(s.actor_sizes) + ", expected [" + std::to_string(in) +
               ", ..., " + std::to_string(actor_out) + "]");
  }
  if (!GoodSizes(s.critic_sizes) || s.critic_sizes.front() != in + k ||
      (s.algorithm != "tqc" && s.critic_sizes.back() != 1)) {
    return bad("critic sizes " + Sizes(s.critic_sizes) + ", expected [" + std::to_string(in + k) +
               ", ..., " + (s.algorithm == "tqc" ? "M" : "1") + "]");
  }
  if (s.num_critics != CriticsOf(s.algorithm)) {
    return bad(std::to_string(s.num_critics) + " critics, " + s.algorithm + " has " +
               std::to_string(CriticsOf(s.algorithm)));
  }
  const int64_t params =
      MlpParameterCount(s.actor_sizes) + s.num_critics * MlpParameterCount(s.critic_sizes);
  if (static_cast<int64_t>(s.params.size()) != params) {
    return bad(std::to_string(s.params.size()) + " parameters, the sizes imply " +
               std::to_string(params));
  }
  const auto od = static_cast<size_t>(obs_dim_), gd = static_cast<size_t>(goal_dim_);
  if (s.obs_mean.size() != od || s.obs_std.size() != od || s.goal_mean.size() != gd ||
      s.goal_std.size() != gd) {
    return bad("normaliser lengths " + std::to_string(s.obs_mean.size()) + "/" +
               std::to_string(s.obs_std.size()) + " and " + std::to_string(s.goal_mean.size()) +
               "/" + std::to_string(s.goal_std.size()) + ", expected " + std::to_string(od) +
               " and " + std::to_string(gd));
  }
  if (!(s.gamma > 0.0f && s.gamma < 1.0f)) {
    *error = at + "gamma " + std::to_string(s.gamma) + " outside (0, 1)";
    return SnapshotProblem::kNotFinite;
  }
  const auto positive = [](const std::vector<double>& v) {
    return std::all_of(v.begin(), v.end(), [](double x) { return x > 0.0; });
  };
  if (!AllFinite(s.params) || !AllFinite(s.obs_mean) || !AllFinite(s.obs_std) ||
      !AllFinite(s.goal_mean) || !AllFinite(s.goal_std) || !positive(s.obs_std) ||
      !positive(s.goal_std)) {
    *error = at + "NaN, Inf or a std <= 0";
    return SnapshotProblem::kNotFinite;
  }
  return SnapshotProblem::kNone;
}

SnapshotProblem PolicyTargets::Load(const PolicySnapshot& s, const std::string& run_id,
                                    std::string* error) {
  const SnapshotProblem problem = Check(s, run_id, error);
  if (problem != SnapshotProblem::kNone) return problem;
  gaussian_ = Gaussian(s.algorithm);
  const bool same_shape = ready_ && snapshot_.algorithm == s.algorithm &&
                          snapshot_.actor_sizes == s.actor_sizes &&
                          snapshot_.critic_sizes == s.critic_sizes;
  if (!same_shape) {
    actor_.clear();
    critics_.clear();
    actor_.push_back(
        MakeMlp(s.actor_sizes, gaussian_ ? nn::Activation::kIdentity : nn::Activation::kTanh));
    for (int j = 0; j < s.num_critics; ++j) {
      critics_.push_back(MakeMlp(s.critic_sizes, nn::Activation::kIdentity));
    }
  }
  snapshot_ = s;
  size_t at = 0;
  Fill(actor_[0], snapshot_.params, &at);
  for (nn::Mlp& q : critics_) Fill(q, snapshot_.params, &at);
  ready_ = true;
  error->clear();
  return SnapshotProblem::kNone;
}

void PolicyTargets::Normalize(const float* obs, const float* goal, int n) {
  const int in = obs_dim_ + goal_dim_;
  nn::MatrixMap x = inputs_.View(n, in);
  NormalizeRows(obs, n, obs_dim_, snapshot_.obs_mean, snapshot_.obs_std, in, x.data());
  NormalizeRows(goal, n, goal_dim_, snapshot_.goal_mean, snapshot_.goal_std, in,
                x.data() + obs_dim_);
}

void PolicyTargets::Act(int n) {
  const nn::ConstMatrixMap x(inputs_.View(n, obs_dim_ + goal_dim_).data(), n, obs_dim_ + goal_dim_);
  const nn::ConstMatrixMap out = actor_[0].Forward(x);
  nn::MatrixMap pi = pi_.View(n, action_dim_);
  if (gaussian_) {
    pi = out.leftCols(action_dim_).array().tanh().matrix();  // the deterministic tanh(mu)
  } else {
    pi = out;  // the target actor's tanh output
  }
}

void PolicyTargets::PolicyActions(const float* obs, const float* goal, int n, float* actions) {
  if (!ready_) throw std::logic_error("PolicyTargets::PolicyActions before a snapshot");
  Normalize(obs, goal, n);
  Act(n);
  nn::MatrixMap(actions, n, action_dim_) = pi_.View(n, action_dim_);
}

void PolicyTargets::BootstrappedTargets(const float* next_obs, const float* goal,
                                        const float* reward, int n, float* y) {
  if (!ready_) throw std::logic_error("PolicyTargets::BootstrappedTargets before a snapshot");
  const int in = obs_dim_ + goal_dim_;
  Normalize(next_obs, goal, n);
  Act(n);
  nn::MatrixMap sa = sa_.View(n, in + action_dim_);
  sa.leftCols(in) = inputs_.View(n, in);
  sa.rightCols(action_dim_) = pi_.View(n, action_dim_);
  nn::MatrixMap q = next_q_.View(n, 1);
  for (size_t j = 0; j < critics_.size(); ++j) {
    const nn::ConstMatrixMap out = critics_[j].Forward(sa);
    if (j == 0) {
      q = out.rowwise().mean();
    } else {
      q = q.cwiseMin(out.rowwise().mean());  // the twin minimum
    }
  }
  // y = clip(r + gamma Q'(s', pi(s')), -1/(1-gamma), 0), as BellmanTargets with clip.
  const float gamma = snapshot_.gamma, lo = -1.0f / (1.0f - gamma);
  for (int i = 0; i < n; ++i) y[i] = std::clamp(reward[i] + gamma * q(i, 0), lo, 0.0f);
}

}  // namespace bdrl::uncertainty
