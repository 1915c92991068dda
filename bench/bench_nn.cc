// bdrl::nn benchmarks: one full SAC update (the agent's inner loop) and batch-1 action latency.
//
//   BM_SacUpdate   items_per_second = SAC updates/s; GFLOP/s counts every GEMM/GEMV done.
//   BM_MlpForward  items_per_second = actor forward passes/s at batch 1.
//
// Networks as the Fetch configuration: obs 28 (25 + 3 goal), action 4, 3 x 256 ReLU, batch 256.

#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "common/nn/gemm.h"
#include "common/nn/init.h"
#include "common/nn/loss.h"
#include "common/nn/mlp.h"
#include "common/nn/optim.h"
#include "common/nn/tanh_gaussian.h"

namespace bdrl::nn {
namespace {

constexpr int kObs = 28;
constexpr int kAct = 4;
constexpr int kHidden = 256;
constexpr int kBatch = 256;

MlpConfig ActorConfig() { return {{kObs, kHidden, kHidden, kHidden, 2 * kAct}}; }
MlpConfig CriticConfig() { return {{kObs + kAct, kHidden, kHidden, kHidden, 1}}; }

std::vector<Parameter> Concat(std::vector<Parameter> a, const std::vector<Parameter>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// SAC with twin critics and automatic temperature (Haarnoja et al. 2018, arXiv 1812.05905),
// update order as Stable-Baselines3: critics, actor, temperature, Polyak targets.
class SacUpdater {
 public:
  explicit SacUpdater(Rng& rng)
      : actor_(ActorConfig()),
        q1_(CriticConfig()),
        q2_(CriticConfig()),
        q1_target_(CriticConfig()),
        q2_target_(CriticConfig()),
        actor_opt_((InitPyTorchDefault(actor_, rng), actor_.parameters("actor.")), {3e-4f}),
        critic_opt_((InitPyTorchDefault(q1_, rng), InitPyTorchDefault(q2_, rng),
                     Concat(q1_.parameters("q1."), q2_.parameters("q2."))),
                    {3e-4f}),
        alpha_opt_({{"log_alpha", &log_alpha_, &grad_log_alpha_}}, {3e-4f}) {
    HardUpdate(q1_target_.parameters(), q1_.parameters());
    HardUpdate(q2_target_.parameters(), q2_.parameters());
    obs_ = Matrix::Random(kBatch, kObs);
    next_obs_ = Matrix::Random(kBatch, kObs);
    reward_ = -Matrix::Ones(kBatch, 1);
    q_in_.resize(kBatch, kObs + kAct);
    target_.resize(kBatch, 1);
    dq_.resize(kBatch, 1);
    dq2_.resize(kBatch, 1);
    d_actor_.resize(kBatch, 2 * kAct);
    grad_a_.resize(kBatch, kAct);
    grad_logp_.resize(kBatch, 1);
    rows1_.reserve(kBatch);
    rows2_.reserve(kBatch);
    q_in_.leftCols(kObs) = obs_;
    q_in_.rightCols(kAct) = Matrix::Random(kBatch, kAct);
  }

  void Update(Rng& rng) {
    const float alpha = std::exp(log_alpha_(0, 0));
    // Soft Bellman target (Eq. 3 with the twin-critic minimum): y = r + gamma (min Q' - a log pi).
    ConstMatrixMap next_out = actor_.Forward(next_obs_);
    pi_next_.Sample(next_out.leftCols(kAct), next_out.rightCols(kAct), rng);
    next_in_.resize(kBatch, kObs + kAct);
    next_in_.leftCols(kObs) = next_obs_;
    next_in_.rightCols(kAct) = pi_next_.action();
    ConstMatrixMap tq1 = q1_target_.Forward(next_in_);
    ConstMatrixMap tq2 = q2_target_.Forward(next_in_);
    target_ = reward_.array() +
              kGamma * (tq1.array().min(tq2.array()) - alpha * pi_next_.log_prob().array());

    // Critic loss (Eq. 5): J_Q = 1/2 E[(Q(s, a) - y)^2] for each critic.
    CriticStep(q1_, dq_);
    CriticStep(q2_, dq2_);
    critic_opt_.Step();

    // Actor loss (Eq. 12): J_pi = E[alpha log pi(a|s) - min_i Q_i(s, a)], a reparameterised.
    ConstMatrixMap out = actor_.Forward(obs_);
    pi_.Sample(out.leftCols(kAct), out.rightCols(kAct), rng);
    q_in_.rightCols(kAct) = pi_.action();
    ConstMatrixMap pq1 = q1_.Forward(q_in_);
    ConstMatrixMap pq2 = q2_.Forward(q_in_);
    // d(-min(q1, q2))/dq is -1/B on the smaller critic only, so each critic backpropagates
    // just its own rows, and only dL/da: no critic weight gradients, no observation gradients.
    const float inv_b = 1.0f / kBatch;
    rows1_.clear();
    rows2_.clear();
    for (Index r = 0; r < kBatch; ++r) (pq1(r, 0) <= pq2(r, 0) ? rows1_ : rows2_).push_back(r);
    ThroughCritic(q1_, rows1_);
    ThroughCritic(q2_, rows2_);
    grad_logp_.setConstant(alpha * inv_b);
    pi_.Backward(grad_a_, grad_logp_, d_actor_.leftCols(kAct), d_actor_.rightCols(kAct));
    actor_.Backward(d_actor_);  // no input gradient for the first layer
    actor_opt_.Step();

    // Temperature loss (Eq. 18) on log alpha: J = -E[log_alpha (log pi + target_entropy)].
    grad_log_alpha_(0, 0) = -(pi_.log_prob().array() + kTargetEntropy).mean();
    alpha_opt_.Step();

    SoftUpdate(q1_target_.parameters(), q1_.parameters(), kTau);
    SoftUpdate(q2_target_.parameters(), q2_.parameters(), kTau);
  }

 private:
  static constexpr float kGamma = 0.98f;
  static constexpr float kTau = 0.005f;
  static constexpr float kTargetEntropy = -static_cast<float>(kAct);

  void CriticStep(Mlp& critic, Matrix& grad) {
    q_in_.rightCols(kAct) = replay_action_;
    ConstMatrixMap q = critic.Forward(q_in_);
    MseLoss(q, target_, grad);
    grad *= 0.5f;
    critic.Backward(grad);  // weight gradients only
  }

  // grad_a_ rows <- dL/da through `critic` for the given rows, each with dL/dq = -1/B.
  void ThroughCritic(Mlp& critic, const std::vector<Index>& rows) {
    BackwardOptions options;
    options.param_grads = false;
    options.input_grad = true;
    options.input_grad_from_col = kObs;
    options.rows = &rows;
    const auto n = static_cast<Index>(rows.size());
    dq_.topRows(n).setConstant(-1.0f / kBatch);
    critic.Backward(dq_.topRows(n), options);
    ConstMatrixMap da = critic.input_grad();
    for (Index k = 0; k < n; ++k) grad_a_.row(rows[static_cast<std::size_t>(k)]) = da.row(k);
  }

  Mlp actor_, q1_, q2_, q1_target_, q2_target_;
  Matrix log_alpha_ = Matrix::Zero(1, 1);
  Matrix grad_log_alpha_ = Matrix::Zero(1, 1);
  Adam actor_opt_, critic_opt_, alpha_opt_;
  TanhGaussian pi_, pi_next_;
  Matrix obs_, next_obs_, reward_, replay_action_ = Matrix::Random(kBatch, kAct);
  Matrix q_in_, next_in_, target_, dq_, dq2_, d_actor_, grad_a_, grad_logp_;
  std::vector<Index> rows1_, rows2_;
};

void BM_SacUpdate(benchmark::State& state) {
  Eigen::setNbThreads(1);
  Rng rng(1);
  SacUpdater sac(rng);
  sac.Update(rng);  // warm-up: buffers reach their final sizes
  const std::uint64_t flops_before = GemmFlopCount();
  for (auto _ : state) sac.Update(rng);
  const auto flops = static_cast<double>(GemmFlopCount() - flops_before);
  state.SetItemsProcessed(state.iterations());
  state.counters["GFLOP/s"] = benchmark::Counter(flops / 1e9, benchmark::Counter::kIsRate);
  state.counters["GFLOP/update"] = flops / 1e9 / static_cast<double>(state.iterations());
}
BENCHMARK(BM_SacUpdate)->Unit(benchmark::kMillisecond)->MinTime(3.0);

void BM_MlpForward(benchmark::State& state) {
  Eigen::setNbThreads(1);
  Rng rng(2);
  Mlp actor(ActorConfig());
  InitPyTorchDefault(actor, rng);
  const Matrix obs = Matrix::Random(state.range(0), kObs);
  actor.Forward(obs);
  for (auto _ : state) benchmark::DoNotOptimize(actor.Forward(obs).data());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_MlpForward)->Arg(1)->Arg(256)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace bdrl::nn

BENCHMARK_MAIN();
