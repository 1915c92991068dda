// Tanh-squashed Gaussian: log-probability against the textbook formula, stability for large
// pre-squash values, and reparameterised gradients against finite differences.

#include <gtest/gtest.h>

#include <cmath>

#include "common/nn/grad_check.h"
#include "common/nn/tanh_gaussian.h"

namespace bdrl::nn {
namespace {

TEST(NnTanhGaussianTest, LogProbMatchesNaiveFormulaForModerateValues) {
  Rng rng(31);
  const Matrix mu = RandomMatrix(5, 4, rng);
  const Matrix log_std = RandomMatrix(5, 4, rng);
  Matrix eps = RandomMatrix(5, 4, rng, 1.5f);
  TanhGaussian pi;
  pi.SampleWithNoise(mu, log_std, eps);
  for (Index r = 0; r < 5; ++r) {
    double expected = 0.0;
    for (Index c = 0; c < 4; ++c) {
      const double s = std::exp(static_cast<double>(log_std(r, c)));
      const double u = mu(r, c) + s * eps(r, c);
      EXPECT_NEAR(pi.pre_tanh()(r, c), u, 1e-5);
      EXPECT_NEAR(pi.action()(r, c), std::tanh(u), 1e-5);
      const double z = (u - mu(r, c)) / s;
      expected += -0.5 * z * z - std::log(s) - 0.5 * std::log(2.0 * M_PI) -
                  std::log(1.0 - std::tanh(u) * std::tanh(u));
    }
    EXPECT_NEAR(pi.log_prob()(r, 0), expected, 1e-4);
  }
}

TEST(NnTanhGaussianTest, StableCorrectionForLargePreSquashValues) {
  // Naive log(1 - tanh(u)^2) is -inf in float for |u| > 9; the stable form is about 2 log 2 - 2|u|.
  for (float u : {10.0f, 30.0f, -30.0f, 80.0f}) {
    const float v = TanhGaussian::LogOneMinusTanhSquared(u);
    EXPECT_TRUE(std::isfinite(v));
    EXPECT_NEAR(v, 2.0 * std::log(2.0) - 2.0 * std::fabs(u), 1e-3 * std::fabs(u));
  }
  EXPECT_NEAR(TanhGaussian::LogOneMinusTanhSquared(0.3f),
              std::log(1.0 - std::tanh(0.3) * std::tanh(0.3)), 1e-6);
  Matrix mu = Matrix::Constant(1, 2, 40.0f), log_std = Matrix::Zero(1, 2), eps = Matrix::Ones(1, 2);
  TanhGaussian pi;
  pi.SampleWithNoise(mu, log_std, eps);
  EXPECT_TRUE(std::isfinite(pi.log_prob()(0, 0)));
}

TEST(NnTanhGaussianTest, ReparameterisedGradientsMatchFiniteDifferences) {
  Rng rng(32);
  Matrix mu = RandomMatrix(6, 3, rng);
  Matrix log_std = RandomMatrix(6, 3, rng);
  const Matrix eps = RandomMatrix(6, 3, rng, 1.5f);
  const Matrix c_a = RandomMatrix(6, 3, rng);   // dL/da
  const Matrix c_lp = RandomMatrix(6, 1, rng);  // dL/dlog_pi
  TanhGaussian pi;
  auto loss = [&] {
    pi.SampleWithNoise(mu, log_std, eps);
    return Contract(c_a, pi.action()) + Contract(c_lp, pi.log_prob());
  };
  loss();
  Matrix g_mu(6, 3), g_ls(6, 3);
  pi.Backward(c_a, c_lp, g_mu, g_ls);
  constexpr double kAtol = 2e-3, kRtol = 2e-3;
  EXPECT_LE(MaxScaledError(g_mu, NumericalGradient(loss, mu, 1e-2f), kAtol, kRtol), 1.0);
  EXPECT_LE(MaxScaledError(g_ls, NumericalGradient(loss, log_std, 1e-2f), kAtol, kRtol), 1.0);
}

TEST(NnTanhGaussianTest, ClampedLogStdHasZeroGradient) {
  Matrix mu = Matrix::Zero(1, 3), raw(1, 3), eps = Matrix::Ones(1, 3);
  raw << -30.0f, 0.5f, 5.0f;
  TanhGaussian pi(-20.0f, 2.0f);
  pi.SampleWithNoise(mu, raw, eps);
  EXPECT_NEAR(pi.pre_tanh()(0, 2), std::exp(2.0f), 1e-4f);  // clamped to log_std_max
  Matrix g_mu(1, 3), g_ls(1, 3);
  pi.Backward(Matrix::Ones(1, 3), Matrix::Ones(1, 1), g_mu, g_ls);
  EXPECT_EQ(g_ls(0, 0), 0.0f);
  EXPECT_NE(g_ls(0, 1), 0.0f);
  EXPECT_EQ(g_ls(0, 2), 0.0f);
}

TEST(NnTanhGaussianTest, SeededSamplingIsDeterministicAndStandardNormal) {
  const Matrix mu = Matrix::Zero(4000, 1), log_std = Matrix::Zero(4000, 1);
  TanhGaussian a, b;
  Rng ra(5), rb(5);
  a.Sample(mu, log_std, ra);
  b.Sample(mu, log_std, rb);
  EXPECT_EQ(Matrix(a.action()), Matrix(b.action()));
  const Matrix eps = a.noise();
  EXPECT_NEAR(eps.mean(), 0.0f, 0.05f);  // 4000 draws: std of the mean 0.016
  EXPECT_NEAR(eps.squaredNorm() / 4000.0f, 1.0f, 0.07f);
  Matrix action(4000, 1);
  TanhGaussian::MeanAction(mu, action);
  EXPECT_TRUE((action.array() == 0.0f).all());
}

}  // namespace
}  // namespace bdrl::nn
