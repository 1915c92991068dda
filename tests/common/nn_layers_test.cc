// Gemm against a double reference; Linear, activations and dropout against finite differences.

#include <gtest/gtest.h>

#include <cmath>

#include "common/nn/gemm.h"
#include "common/nn/grad_check.h"
#include "common/nn/layers.h"

namespace bdrl::nn {
namespace {

// Tolerances: float32 forward, double loss; step 1e-2 on smooth functions (error ~h^2).
constexpr float kStep = 1e-2f;
constexpr double kAtol = 2e-3;
constexpr double kRtol = 2e-3;

TEST(NnGemmTest, MatchesDoubleReferenceForAllTransposesAndShapes) {
  Rng rng(1);
  const Index shapes[][3] = {{1, 7, 5},    {9, 1, 4},       {3, 4, 1},    {2, 3, 4},
                             {64, 48, 32}, {256, 256, 256}, {37, 129, 65}};
  for (const auto& s : shapes) {
    const Index m = s[0], n = s[1], k = s[2];
    for (int ta = 0; ta < 2; ++ta) {
      for (int tb = 0; tb < 2; ++tb) {
        const Matrix a = ta ? RandomMatrix(k, m, rng) : RandomMatrix(m, k, rng);
        const Matrix b = tb ? RandomMatrix(n, k, rng) : RandomMatrix(k, n, rng);
        Matrix c = RandomMatrix(m, n, rng);
        Eigen::MatrixXd ad = a.cast<double>();
        Eigen::MatrixXd bd = b.cast<double>();
        if (ta) ad.transposeInPlace();
        if (tb) bd.transposeInPlace();
        const Eigen::MatrixXd expected = 0.5 * ad * bd + 2.0 * c.cast<double>();
        Gemm(a, ta ? Op::kTranspose : Op::kNone, b, tb ? Op::kTranspose : Op::kNone, c, 0.5f, 2.0f);
        EXPECT_LT((c.cast<double>() - expected).cwiseAbs().maxCoeff(), 1e-4 * k)
            << m << "x" << n << "x" << k << " ta=" << ta << " tb=" << tb;
      }
    }
  }
}

TEST(NnGemmTest, BetaZeroIgnoresNanInOutputAndCountsFlops) {
  Rng rng(2);
  const Matrix a = RandomMatrix(32, 16, rng);
  const Matrix b = RandomMatrix(16, 8, rng);
  Matrix c = Matrix::Constant(32, 8, std::nanf(""));
  const std::uint64_t before = GemmFlopCount();
  Gemm(a, Op::kNone, b, Op::kNone, c);
  EXPECT_EQ(GemmFlopCount() - before, 2u * 32 * 16 * 8);
  EXPECT_TRUE(c.allFinite());
  EXPECT_LT((c - a * b).cwiseAbs().maxCoeff(), 1e-5f);
}

TEST(NnGemmTest, RejectsMismatchedShapes) {
  const Matrix a(3, 4), b(5, 2);
  Matrix c(3, 2);
  EXPECT_THROW(Gemm(a, Op::kNone, b, Op::kNone, c), std::invalid_argument);
}

TEST(NnLinearTest, GradientsMatchFiniteDifferences) {
  Rng rng(3);
  Linear layer(5, 4);
  layer.weight() = RandomMatrix(5, 4, rng);
  layer.bias() = RandomMatrix(1, 4, rng);
  Matrix x = RandomMatrix(6, 5, rng);
  const Matrix c = RandomMatrix(6, 4, rng);  // L = sum c .* y, so dL/dy = c
  Matrix y(6, 4);
  auto loss = [&] {
    layer.Forward(x, y);
    return Contract(c, y);
  };
  layer.AccumulateParamGrads(x, c, false);
  Matrix dx(6, 5);
  layer.InputGrad(c, dx);
  EXPECT_LE(MaxScaledError(layer.grad_weight(), NumericalGradient(loss, layer.weight(), kStep),
                           kAtol, kRtol),
            1.0);
  EXPECT_LE(
      MaxScaledError(layer.grad_bias(), NumericalGradient(loss, layer.bias(), kStep), kAtol, kRtol),
      1.0);
  EXPECT_LE(MaxScaledError(dx, NumericalGradient(loss, x, kStep), kAtol, kRtol), 1.0);
}

TEST(NnLinearTest, PartialInputGradAndAccumulation) {
  Rng rng(4);
  Linear layer(6, 3);
  layer.weight() = RandomMatrix(6, 3, rng);
  const Matrix x = RandomMatrix(4, 6, rng);
  const Matrix dy = RandomMatrix(4, 3, rng);
  Matrix full(4, 6), tail(4, 2);
  layer.InputGrad(dy, full);
  layer.InputGrad(dy, tail, 4);
  EXPECT_LT((tail - full.rightCols(2)).cwiseAbs().maxCoeff(), 1e-6f);
  layer.AccumulateParamGrads(x, dy, false);
  const Matrix once = layer.grad_weight();
  layer.AccumulateParamGrads(x, dy, true);
  EXPECT_LT((layer.grad_weight() - 2.0f * once).cwiseAbs().maxCoeff(), 1e-5f);
}

void CheckActivation(Activation activation) {
  Rng rng(5);
  Matrix z = RandomMatrix(5, 7, rng, 2.0f);
  // Keep ReLU inputs away from its kink so the central difference is exact.
  for (Index i = 0; i < z.size(); ++i) {
    if (std::fabs(z.data()[i]) < 0.05f) z.data()[i] = 0.3f;
  }
  const Matrix c = RandomMatrix(5, 7, rng);
  auto loss = [&] {
    Matrix y = z;
    ApplyActivation(activation, y);
    return Contract(c, y);
  };
  Matrix y = z;
  ApplyActivation(activation, y);
  Matrix grad = c;
  ActivationBackward(activation, y, grad);
  EXPECT_LE(MaxScaledError(grad, NumericalGradient(loss, z, 1e-3f), kAtol, kRtol), 1.0);
}

TEST(NnActivationTest, ReluGradient) { CheckActivation(Activation::kRelu); }
TEST(NnActivationTest, TanhGradient) { CheckActivation(Activation::kTanh); }
TEST(NnActivationTest, IdentityGradient) { CheckActivation(Activation::kIdentity); }

TEST(NnActivationTest, FusedBiasActivationMatchesSeparate) {
  Rng rng(6);
  const Matrix z = RandomMatrix(4, 5, rng);
  const Matrix b = RandomMatrix(1, 5, rng);
  for (Activation a : {Activation::kIdentity, Activation::kRelu, Activation::kTanh}) {
    Matrix fused = z, separate = z;
    AddBiasAndActivate(b, a, fused);
    separate.rowwise() += b.row(0);
    ApplyActivation(a, separate);
    EXPECT_LT((fused - separate).cwiseAbs().maxCoeff(), 1e-6f);
  }
}

TEST(NnDropoutTest, FixedMaskGradient) {
  Rng rng(7);
  Matrix mask(4, 6);
  SampleDropoutMask(0.3f, rng, mask);
  Matrix x = RandomMatrix(4, 6, rng);
  const Matrix c = RandomMatrix(4, 6, rng);
  auto loss = [&] {
    Matrix y(4, 6);
    ApplyDropout(mask, x, y);
    return Contract(c, y);
  };
  Matrix grad(4, 6);
  ApplyDropout(mask, c, grad);  // backward is the same masked product
  EXPECT_LE(MaxScaledError(grad, NumericalGradient(loss, x, kStep), kAtol, kRtol), 1.0);
}

TEST(NnDropoutTest, MaskIsInvertedAndSeeded) {
  Rng rng(8), same(8);
  Matrix mask(200, 100), again(200, 100);
  SampleDropoutMask(0.25f, rng, mask);
  SampleDropoutMask(0.25f, same, again);
  EXPECT_EQ(mask, again);
  const float keep = 1.0f / 0.75f;
  EXPECT_TRUE(((mask.array() == 0.0f) || (mask.array() == keep)).all());
  const double dropped = (mask.array() == 0.0f).cast<double>().mean();
  EXPECT_NEAR(dropped, 0.25, 0.01);                    // 20000 draws: std 0.003
  EXPECT_NEAR(mask.cast<double>().mean(), 1.0, 0.02);  // inverted scaling keeps E[x] unchanged
  EXPECT_THROW(SampleDropoutMask(1.0f, rng, mask), std::invalid_argument);
}

}  // namespace
}  // namespace bdrl::nn
