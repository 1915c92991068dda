// The Bayesian network and the uncertainties: batched T-pass == T single passes, U_reward
// properties, out-of-range model uncertainty and recovered heteroscedastic noise.
#include "uncertainty_service/bayesian_network.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "common/nn/layers.h"
#include "common/nn/loss.h"
#include "uncertainty_service/bayesian_trainer.h"
#include "uncertainty_service/return_distribution.h"
#include "uncertainty_service/uncertainty_estimator.h"

namespace bdrl::uncertainty {
namespace {

using nn::Matrix;

std::vector<Matrix> Masks(const nn::Mlp& mlp, int rows, float p, nn::Rng& rng) {
  std::vector<Matrix> masks;
  for (int l = 0; l < mlp.num_layers(); ++l) {
    masks.emplace_back(rows, mlp.layer(l).in_features());
    nn::SampleDropoutMask(p, rng, masks.back());
  }
  return masks;
}

std::vector<Matrix> RowOf(const std::vector<Matrix>& masks, int t) {
  std::vector<Matrix> out;
  for (const Matrix& m : masks) out.emplace_back(m.row(t));
  return out;
}

BayesianNetworkConfig SmallConfig() {
  BayesianNetworkConfig c;
  c.state_dim = 5;
  c.hidden = {32, 16};
  c.return_hidden = 8;
  c.num_bins = 11;
  c.dropout = 0.3f;
  return c;
}

TEST(BayesianNetworkTest, BatchedTPassEqualsTSeparatePassesWithSameMasks) {
  BayesianNetwork net(SmallConfig(), 7);
  const int t_count = 6, k = 4, h = net.feature_dim();
  nn::Rng rng(3);
  Matrix x(t_count, net.input_dim());
  x.rowwise() = Matrix::Random(1, net.input_dim()).row(0);
  const auto trunk_masks = Masks(net.trunk(), t_count, 0.3f, rng);
  const auto head_masks = Masks(net.action_head(), t_count, 0.3f, rng);
  net.ForwardPolicyWithMasks(x, trunk_masks, head_masks);
  const Matrix action = net.action(), log_var = net.log_var(), features = net.features();

  const auto return_masks = Masks(net.return_head(), t_count, 0.3f, rng);
  ReturnHeadEvaluator evaluator;
  evaluator.SetSamplesWithMasks(net, features, return_masks);
  const Matrix candidates = Matrix::Random(3, k);
  const Matrix all = evaluator.EvaluateAll(net, candidates);
  const Matrix paired = evaluator.EvaluatePaired(net, action);

  for (int t = 0; t < t_count; ++t) {
    net.ForwardPolicyWithMasks(x.row(t), RowOf(trunk_masks, t), RowOf(head_masks, t));
    EXPECT_LT((net.action() - action.row(t)).cwiseAbs().maxCoeff(), 1e-5f) << "t " << t;
    EXPECT_LT((net.log_var() - log_var.row(t)).cwiseAbs().maxCoeff(), 1e-5f);
    for (int c = 0; c <= 3; ++c) {
      Matrix in(1, h + k);
      in << features.row(t), (c < 3 ? Matrix(candidates.row(c)) : Matrix(action.row(t)));
      Matrix probs = net.return_head().ForwardWithMasks(in, RowOf(return_masks, t));
      nn::LogSoftmax(probs, probs);
      probs = probs.array().exp().matrix();
      const Matrix expected = c < 3 ? Matrix(all.row(c * t_count + t)) : Matrix(paired.row(t));
      EXPECT_LT((probs - expected).cwiseAbs().maxCoeff(), 1e-5f) << "t " << t << " c " << c;
    }
  }
}

TEST(ReturnDistributionTest, TwoHotKeepsTheMeanAndKlIsANonNegativeDivergence) {
  const ReturnSupport support = ReturnSupport::ForDiscount(51, 0.98f);
  EXPECT_NEAR(support.v_min(), -50.0f, 1e-3f);
  std::vector<float> p(51), q(51);
  for (float g : {-50.0f, -33.3f, -7.25f, -0.01f, 0.0f, 3.0f}) {
    support.TwoHot(g, p.data());
    EXPECT_NEAR(support.Expectation(p.data()), std::clamp(g, -50.0f, 0.0f), 1e-4f);
  }
  support.TwoHot(-10.0f, p.data());
  support.TwoHot(-20.0f, q.data());
  EXPECT_GT(KlDivergence(p.data(), q.data(), 51), 0.0);
  EXPECT_NEAR(KlDivergence(p.data(), p.data(), 51), 0.0, 1e-12);
}

TEST(UncertaintyEstimatorTest, RewardUncertaintyIsNonNegativeAndZeroWhenEEqualsR) {
  BayesianNetworkConfig config = SmallConfig();
  config.num_bins = 51;
  BayesianNetwork net(config, 11);
  EstimatorConfig ec;
  ec.mc_samples = 20;
  UncertaintyEstimator estimator(net, ec);
  nn::Rng rng(5);
  const Matrix state = Matrix::Random(3, 5), prev = Matrix::Random(3, 4) * 0.5f,
               policy = Matrix::Random(3, 4) * 0.5f;
  estimator.Estimate(state.data(), prev.data(), policy.data(), 3, rng);
  for (int e = 0; e < 3; ++e) {
    EXPECT_GE(estimator.estimate(e).u_reward, 0.0f);
    EXPECT_GT(estimator.estimate(e).u_model, 0.0f);  // dropout 0.3: samples differ
    EXPECT_GT(estimator.estimate(e).u_aleatoric, 0.0f);
  }
  // A return head that ignores the action: R(. | s, a) is the same for every a, so E == R.
  net.return_head().layer(0).weight().bottomRows(4).setZero();
  estimator.Estimate(state.data(), prev.data(), policy.data(), 3, rng);
  for (int e = 0; e < 3; ++e) EXPECT_NEAR(estimator.estimate(e).u_reward, 0.0f, 1e-6f);
}

// uncertainty.selector: upper scores a candidate by mean + kappa * std of its paired advantage,
// lower by mean - kappa * std, on the same dropout draws: upper - lower = 2 kappa std >= 0, and
// the two agree where the spread is zero (kappa 0).
TEST(UncertaintyEstimatorTest, UpperBoundAddsTheSpreadTheLowerBoundSubtracts) {
  BayesianNetwork net_lo(SmallConfig(), 11), net_hi(SmallConfig(), 11);
  EstimatorConfig lower, upper;
  lower.mc_samples = upper.mc_samples = 16;
  lower.kappa = upper.kappa = 1.0f;
  upper.upper_bound = true;
  UncertaintyEstimator lo(net_lo, lower), hi(net_hi, upper);
  const Matrix state = Matrix::Random(3, 5), prev = Matrix::Random(3, 4) * 0.5f,
               policy = Matrix::Random(3, 4) * 0.5f;
  nn::Rng rng_lo(9), rng_hi(9);
  lo.Estimate(state.data(), prev.data(), policy.data(), 3, rng_lo);
  hi.Estimate(state.data(), prev.data(), policy.data(), 3, rng_hi);
  int wider = 0;
  for (int e = 0; e < 3; ++e) {
    EXPECT_EQ(lo.estimate(e).u_model, hi.estimate(e).u_model);  // same draws
    const float d_lo = lo.estimate(e).mean_advantage, d_hi = hi.estimate(e).mean_advantage;
    EXPECT_GE(d_hi, d_lo);
    // mean = (hi + lo) / 2 is the plain mean advantage in both.
    for (int j = 0; j < lower.proposals; ++j) {
      EXPECT_GE(hi.proposal_advantages(e)[j], lo.proposal_advantages(e)[j]);
      wider += hi.proposal_advantages(e)[j] > lo.proposal_advantages(e)[j] + 1e-6f ? 1 : 0;
    }
    EXPECT_GE(hi.estimate(e).policy_score, lo.estimate(e).policy_score);
  }
  EXPECT_GT(wider, 0);  // dropout 0.3: the samples disagree, so the bounds differ
  upper.kappa = lower.kappa = 0.0f;
  UncertaintyEstimator lo0(net_lo, lower), hi0(net_hi, upper);
  nn::Rng a(4), b(4);
  lo0.Estimate(state.data(), prev.data(), policy.data(), 3, a);
  hi0.Estimate(state.data(), prev.data(), policy.data(), 3, b);
  for (int e = 0; e < 3; ++e) {
    EXPECT_EQ(lo0.estimate(e).mean_advantage, hi0.estimate(e).mean_advantage);
  }
}

// uncertainty.selector: thompson. One dropout sample omega per (env, episode): the seed fixes
// the masks, so the same env asked at any step of its episode acts on the same omega (whatever
// Estimate drew in between), a_omega is the action head under exactly those masks, and its
// advantage is Q_omega(a_omega) - Q_omega(a_pi) by the return head under the same omega.
TEST(UncertaintyEstimatorTest, ThompsonKeepsOneDropoutSamplePerEpisode) {
  BayesianNetworkConfig config = SmallConfig();
  config.concrete_dropout = false;  // fixed p: the reference masks below use SampleDropoutMask
  BayesianNetwork net(config, 11), reference(config, 11);
  EstimatorConfig ec;
  ec.mc_samples = 8;
  ec.thompson = true;
  UncertaintyEstimator estimator(net, ec);
  const Matrix state = Matrix::Random(2, 5), prev = Matrix::Random(2, 4) * 0.5f,
               policy = Matrix::Random(2, 4) * 0.5f;
  const uint64_t seeds[2] = {101, 202};
  nn::Rng rng(3);
  estimator.Estimate(state.data(), prev.data(), policy.data(), 2, rng);
  estimator.ThompsonSample(state.data(), prev.data(), policy.data(), 2, seeds);
  Matrix first(2, 4);
  std::vector<float> first_adv(2);
  for (int e = 0; e < 2; ++e) {
    first.row(e) = Eigen::Map<const Eigen::RowVector4f>(estimator.proposal(e, 0));
    first_adv[static_cast<size_t>(e)] = estimator.proposal_advantages(e)[0];
    for (int j = 1; j < ec.proposals; ++j) {
      EXPECT_TRUE(std::isinf(estimator.proposal_advantages(e)[j]));
      EXPECT_LT(estimator.proposal_advantages(e)[j], 0.0f);
    }
  }
  // A later step of the same episodes, after other draws: the same omega, the same actions.
  estimator.Estimate(state.data(), prev.data(), policy.data(), 2, rng);
  estimator.ThompsonSample(state.data(), prev.data(), policy.data(), 2, seeds);
  for (int e = 0; e < 2; ++e) {
    for (int d = 0; d < 4; ++d) EXPECT_EQ(estimator.proposal(e, 0)[d], first(e, d));
    EXPECT_EQ(estimator.proposal_advantages(e)[0], first_adv[static_cast<size_t>(e)]);
  }
  // By hand for env 1: its masks drawn from Rng(seed) in the order trunk, action head, return
  // head, one row each.
  nn::Rng omega(seeds[1]);
  const std::vector<Matrix> trunk = Masks(reference.trunk(), 1, config.dropout, omega);
  const std::vector<Matrix> head = Masks(reference.action_head(), 1, config.dropout, omega);
  const std::vector<Matrix> ret = Masks(reference.return_head(), 1, config.dropout, omega);
  Matrix x(1, 9);
  x << state.row(1), prev.row(1);
  reference.ForwardPolicyWithMasks(x, trunk, head);
  const Matrix a_omega = reference.action();
  for (int d = 0; d < 4; ++d) EXPECT_NEAR(first(1, d), a_omega(0, d), 1e-6f);
  ReturnHeadEvaluator evaluator;
  evaluator.SetSamplesWithMasks(reference, reference.features(), ret);
  const float q_omega =
      reference.support().Expectation(evaluator.EvaluatePaired(reference, a_omega).data());
  const Matrix a_pi = policy.row(1);
  const float q_pi =
      reference.support().Expectation(evaluator.EvaluatePaired(reference, a_pi).data());
  EXPECT_NEAR(first_adv[1], q_omega - q_pi, 1e-5f);
  // Another episode (another seed) samples another omega.
  const uint64_t next[2] = {303, 404};
  estimator.ThompsonSample(state.data(), prev.data(), policy.data(), 2, next);
  EXPECT_GT((Eigen::Map<const Eigen::RowVector4f>(estimator.proposal(1, 0)) - first.row(1)).norm(),
            1e-4f);
}

// A 1-D toy regression through the action head: x = [s, 0, a_prev = 0] (a constant goal input),
// target y in action space.
struct Toy {
  BayesianNetworkConfig config;
  std::unique_ptr<BayesianNetwork> net;
  std::unique_ptr<BayesianTrainer> trainer;
  Toy(float dropout, float weight_decay) {
    config.state_dim = 2;
    config.action_dim = 1;
    config.hidden = {64, 64};
    config.return_hidden = 8;
    config.num_bins = 11;
    config.dropout = dropout;
    net = std::make_unique<BayesianNetwork>(config, 21);
    BayesianTrainerConfig tc;
    tc.weight_decay = weight_decay;
    tc.max_steps = 1;
    trainer = std::make_unique<BayesianTrainer>(*net, 1, 1, tc, 22);
  }
  template <typename Target>
  void Train(int steps, Target target, std::mt19937_64& rng) {
    const int b = 128;
    Matrix x = Matrix::Zero(b, 3), y(b, 1);
    std::vector<float> returns(static_cast<size_t>(b), 0.0f);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (int s = 0; s < steps; ++s) {
      for (int i = 0; i < b; ++i) {
        x(i, 0) = u(rng);
        y(i, 0) = target(x(i, 0), rng);
      }
      trainer->UpdateOnBatch(x, y, returns.data());
    }
  }
  EnvEstimate At(float s, int samples = 100) {
    EstimatorConfig ec;
    ec.mc_samples = samples;
    UncertaintyEstimator estimator(*net, ec);
    nn::Rng rng(static_cast<uint64_t>(1000 * (s + 10)));
    const float state[2] = {s, 0.0f}, prev = 0.0f, policy = 0.0f;
    estimator.Estimate(state, &prev, &policy, 1, rng);
    return estimator.estimate(0);
  }
};

TEST(UncertaintyEstimatorTest, ModelUncertaintyGrowsOutsideTheTrainingRange) {
  Toy toy(0.1f, 1e-4f);
  std::mt19937_64 rng(1);
  toy.Train(
      3000, [](float x, std::mt19937_64&) { return 0.4f * std::sin(2.0f * x); }, rng);
  double in_range = 0.0, out_of_range = 0.0;
  const int n = 21;
  for (int i = 0; i < n; ++i) {
    in_range += toy.At(-1.0f + 2.0f * i / (n - 1)).u_model / n;
    out_of_range += toy.At(3.0f + 1.0f * i / (n - 1)).u_model / n;
  }
  RecordProperty("u_model_ratio", std::to_string(out_of_range / in_range));
  EXPECT_GE(out_of_range, 3.0 * in_range)
      << "in [-1,1]: " << in_range << ", in [3,4]: " << out_of_range;
}

TEST(UncertaintyEstimatorTest, AleatoricUncertaintyRecoversHeteroscedasticNoise) {
  Toy toy(0.05f, 1e-5f);
  std::mt19937_64 rng(2);
  auto sigma = [](float x) { return 0.02f + 0.12f * (x + 1.0f); };
  toy.Train(
      4000,
      [&](float x, std::mt19937_64& r) {
        std::normal_distribution<float> noise(0.0f, 1.0f);
        return 0.3f * std::sin(1.5f * x) + sigma(x) * noise(r);
      },
      rng);
  std::vector<double> truth, predicted;
  for (int i = 0; i < 21; ++i) {
    const float x = -0.95f + 1.9f * i / 20.0f;
    truth.push_back(sigma(x) * sigma(x));
    predicted.push_back(toy.At(x).u_aleatoric);
  }
  double mt = 0, mp = 0;
  for (size_t i = 0; i < truth.size(); ++i) mt += truth[i] / 21, mp += predicted[i] / 21;
  double sxy = 0, sxx = 0, syy = 0;
  for (size_t i = 0; i < truth.size(); ++i) {
    sxy += (truth[i] - mt) * (predicted[i] - mp);
    sxx += (truth[i] - mt) * (truth[i] - mt);
    syy += (predicted[i] - mp) * (predicted[i] - mp);
  }
  const double corr = sxy / std::sqrt(sxx * syy);
  RecordProperty("sigma2_correlation", std::to_string(corr));
  EXPECT_GE(corr, 0.9) << "predicted sigma^2 at x=-0.95: " << predicted.front()
                       << ", at x=0.95: " << predicted.back();
}

}  // namespace
}  // namespace bdrl::uncertainty
