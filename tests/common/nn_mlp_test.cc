// Mlp backward against finite differences, backward options, MC-dropout batching and inits.

#include <gtest/gtest.h>

#include <cmath>

#include "common/nn/grad_check.h"
#include "common/nn/init.h"
#include "common/nn/mlp.h"

namespace bdrl::nn {
namespace {

std::vector<Matrix> RandomMasks(const Mlp& mlp, Index rows, float p, Rng& rng) {
  std::vector<Matrix> masks;
  for (int l = 0; l < mlp.num_layers(); ++l) {
    masks.emplace_back(rows, mlp.layer(l).in_features());
    SampleDropoutMask(p, rng, masks.back());
  }
  return masks;
}

// Checks dL/dx and every dL/dW, dL/db of L = sum c .* mlp(x) against central differences.
void CheckMlpGradients(Activation hidden, float dropout, float step) {
  Rng rng(11);
  Mlp mlp({{5, 8, 7, 3}, hidden, Activation::kTanh, dropout});
  InitPyTorchDefault(mlp, rng);
  Matrix x = RandomMatrix(6, 5, rng);
  const Matrix c = RandomMatrix(6, 3, rng);
  const std::vector<Matrix> masks = RandomMasks(mlp, 6, 0.3f, rng);
  auto forward = [&]() -> ConstMatrixMap {
    return dropout > 0.0f ? mlp.ForwardWithMasks(x, masks) : mlp.Forward(x);
  };
  auto loss = [&] { return Contract(c, forward()); };
  forward();
  BackwardOptions options;
  options.input_grad = true;
  mlp.Backward(c, options);
  const Matrix dx = mlp.input_grad();
  std::vector<Matrix> analytic;
  for (const Parameter& p : mlp.parameters()) analytic.push_back(*p.grad);
  // Tolerance: float32 forward with a double loss; error of a central difference is O(h^2).
  constexpr double kAtol = 3e-3, kRtol = 3e-3;
  EXPECT_LE(MaxScaledError(dx, NumericalGradient(loss, x, step), kAtol, kRtol), 1.0);
  const std::vector<Parameter> params = mlp.parameters();
  for (std::size_t i = 0; i < params.size(); ++i) {
    EXPECT_LE(
        MaxScaledError(analytic[i], NumericalGradient(loss, *params[i].value, step), kAtol, kRtol),
        1.0)
        << params[i].name;
  }
}

TEST(NnMlpTest, TanhGradientsMatchFiniteDifferences) {
  CheckMlpGradients(Activation::kTanh, 0.0f, 1e-2f);
}
// A small step keeps ReLU pre-activations from crossing zero between the two evaluations.
TEST(NnMlpTest, ReluGradientsMatchFiniteDifferences) {
  CheckMlpGradients(Activation::kRelu, 0.0f, 1e-3f);
}
TEST(NnMlpTest, DropoutGradientsMatchFiniteDifferences) {
  CheckMlpGradients(Activation::kTanh, 0.3f, 1e-2f);
}

TEST(NnMlpTest, BackwardOptionsSkipWorkWithoutChangingResults) {
  Rng rng(12);
  Mlp mlp({{6, 16, 16, 1}});
  InitPyTorchDefault(mlp, rng);
  const Matrix x = RandomMatrix(10, 6, rng);
  const Matrix d_out = RandomMatrix(10, 1, rng);
  mlp.Forward(x);
  BackwardOptions full;
  full.input_grad = true;
  mlp.Backward(d_out, full);
  const Matrix dx = mlp.input_grad();
  const Matrix dw0 = mlp.layer(0).grad_weight();

  // Only the last two input columns (e.g. the action of a critic), no weight gradients.
  for (const Parameter& p : mlp.parameters()) p.grad->setConstant(7.0f);
  BackwardOptions through;
  through.param_grads = false;
  through.input_grad = true;
  through.input_grad_from_col = 4;
  mlp.Backward(d_out, through);
  EXPECT_EQ(mlp.input_grad().cols(), 2);
  EXPECT_LT((mlp.input_grad() - dx.rightCols(2)).cwiseAbs().maxCoeff(), 1e-6f);
  for (const Parameter& p : mlp.parameters()) EXPECT_TRUE((p.grad->array() == 7.0f).all());

  // Accumulation adds to existing gradients.
  mlp.Backward(d_out);
  mlp.Backward(d_out, {true, true, false, 0, nullptr});
  EXPECT_LT((mlp.layer(0).grad_weight() - 2.0f * dw0).cwiseAbs().maxCoeff(), 1e-5f);
}

TEST(NnMlpTest, RowSubsetBackwardEqualsZeroGradientOnOtherRows) {
  Rng rng(13);
  Mlp mlp({{5, 12, 12, 2}, Activation::kRelu, Activation::kIdentity, 0.2f});
  InitPyTorchDefault(mlp, rng);
  const Matrix x = RandomMatrix(9, 5, rng);
  mlp.Forward(x, rng);
  const std::vector<Index> rows = {7, 2, 3};
  Matrix d_dense = Matrix::Zero(9, 2);
  const Matrix d_rows = RandomMatrix(3, 2, rng);
  for (std::size_t k = 0; k < rows.size(); ++k) d_dense.row(rows[k]) = d_rows.row(Index(k));
  BackwardOptions options;
  options.input_grad = true;
  mlp.Backward(d_dense, options);
  const Matrix dx_dense = mlp.input_grad();
  const Matrix dw_dense = mlp.layer(1).grad_weight();
  options.rows = &rows;
  mlp.Backward(d_rows, options);
  ASSERT_EQ(mlp.input_grad().rows(), 3);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    EXPECT_LT((mlp.input_grad().row(Index(k)) - dx_dense.row(rows[k])).cwiseAbs().maxCoeff(),
              1e-6f);
  }
  EXPECT_LT((mlp.layer(1).grad_weight() - dw_dense).cwiseAbs().maxCoeff(), 1e-5f);
}

TEST(NnMlpTest, BatchedMonteCarloPassEqualsSeparatePasses) {
  Rng rng(14);
  Mlp mlp({{4, 32, 32, 3}, Activation::kRelu, Activation::kIdentity, 0.1f});
  InitPyTorchDefault(mlp, rng);
  const Matrix x = RandomMatrix(1, 4, rng);
  constexpr int kSamples = 20;
  const Matrix repeated = x.replicate(kSamples, 1);
  const std::vector<Matrix> masks = RandomMasks(mlp, kSamples, 0.1f, rng);
  const Matrix batched = mlp.ForwardWithMasks(repeated, masks);
  for (int t = 0; t < kSamples; ++t) {
    std::vector<Matrix> one;
    for (const Matrix& m : masks) one.push_back(m.row(t));
    const Matrix single = mlp.ForwardWithMasks(x, one);
    EXPECT_LT((single - batched.row(t)).cwiseAbs().maxCoeff(), 1e-5f) << "sample " << t;
  }
}

TEST(NnMlpTest, DropoutIsOffInForwardAndSeededInTraining) {
  Rng init(15);
  Mlp mlp({{3, 16, 2}, Activation::kRelu, Activation::kIdentity, 0.5f});
  InitPyTorchDefault(mlp, init);
  const Matrix x = Matrix::Ones(4, 3);
  const Matrix eval1 = mlp.Forward(x);
  Rng a(1), b(1);
  const Matrix train_a = mlp.Forward(x, a);
  const Matrix train_b = mlp.Forward(x, b);
  EXPECT_EQ(train_a, train_b);
  EXPECT_NE(train_a, eval1);
  EXPECT_EQ(mlp.Forward(x), eval1);
  EXPECT_THROW(mlp.mask(0), std::logic_error);
}

TEST(NnMlpTest, RejectsBadShapes) {
  EXPECT_THROW(Mlp({{3}}), std::invalid_argument);
  EXPECT_THROW(Mlp({{3, 0, 2}}), std::invalid_argument);
  Mlp mlp({{3, 4, 2}});
  EXPECT_THROW(mlp.Forward(Matrix::Zero(2, 5)), std::invalid_argument);
  mlp.Forward(Matrix::Zero(2, 3));
  EXPECT_THROW(mlp.Backward(Matrix::Zero(3, 2)), std::invalid_argument);
  EXPECT_THROW(mlp.ForwardWithMasks(Matrix::Zero(2, 3), {}), std::invalid_argument);
}

TEST(NnInitTest, SameSeedSameInitDifferentSeedDifferent) {
  Mlp a({{28, 256, 256, 8}}), b({{28, 256, 256, 8}}), c({{28, 256, 256, 8}});
  Rng ra(42), rb(42), rc(43);
  InitPyTorchDefault(a, ra);
  InitPyTorchDefault(b, rb);
  InitPyTorchDefault(c, rc);
  for (int l = 0; l < a.num_layers(); ++l) {
    EXPECT_EQ(a.layer(l).weight(), b.layer(l).weight());
    EXPECT_EQ(a.layer(l).bias(), b.layer(l).bias());
    EXPECT_NE(a.layer(l).weight(), c.layer(l).weight());
  }
}

TEST(NnInitTest, PyTorchDefaultBoundsAndVariance) {
  Rng rng(16);
  Linear layer(256, 256);
  InitPyTorchDefault(layer, rng);
  const float bound = 1.0f / 16.0f;
  EXPECT_LE(layer.weight().cwiseAbs().maxCoeff(), bound);
  EXPECT_LE(layer.bias().cwiseAbs().maxCoeff(), bound);
  // U(-b, b) has variance b^2 / 3; 65536 draws give about 0.6 % relative error.
  const double var = layer.weight().cast<double>().squaredNorm() / 65536.0;
  EXPECT_NEAR(var, bound * bound / 3.0, 0.03 * bound * bound / 3.0);
}

TEST(NnInitTest, OrthogonalHasOrthonormalColumnsOrRowsTimesGain) {
  Rng rng(17);
  for (auto [in, out] : {std::pair{64, 16}, std::pair{16, 64}, std::pair{32, 32}}) {
    Linear layer(in, out);
    InitOrthogonal(layer, 2.0f, rng);
    const Eigen::MatrixXd w = layer.weight().cast<double>();
    const Eigen::MatrixXd gram = in >= out ? Eigen::MatrixXd(w.transpose() * w) : w * w.transpose();
    const Eigen::MatrixXd expected = 4.0 * Eigen::MatrixXd::Identity(gram.rows(), gram.cols());
    EXPECT_LT((gram - expected).cwiseAbs().maxCoeff(), 1e-5) << in << "x" << out;
    EXPECT_TRUE((layer.bias().array() == 0.0f).all());
  }
}

TEST(NnInitTest, XavierUniformBound) {
  Rng rng(18);
  Linear layer(100, 50);
  InitXavierUniform(layer, 1.0f, rng);
  const float bound = std::sqrt(6.0f / 150.0f);
  EXPECT_LE(layer.weight().cwiseAbs().maxCoeff(), bound);
  EXPECT_GT(layer.weight().cwiseAbs().maxCoeff(), 0.95f * bound);
}

// Concrete dropout: dL/drho of every layer's rate (and the weights, through the relaxed masks)
// against central differences, with the same uniform noise in every pass; the regulariser's
// gradient likewise.
TEST(NnMlpTest, ConcreteDropoutGradientsMatchFiniteDifferences) {
  Rng init(21);
  MlpConfig config{{5, 8, 7, 3}, Activation::kRelu, Activation::kTanh, 0.2f};
  config.concrete_dropout = true;
  config.concrete_temperature = 0.5f;  // smooth enough for differences in float32
  Mlp mlp(config);
  InitPyTorchDefault(mlp, init);
  const Matrix x = RandomMatrix(6, 5, init);
  const Matrix c = RandomMatrix(6, 3, init);
  auto loss = [&] {
    Rng noise(7);  // the same u in every pass
    return Contract(c, mlp.Forward(x, noise)) + mlp.AddDropoutRegulariser(0.0);
  };
  Rng noise(7);
  mlp.Forward(x, noise);
  mlp.Backward(c);
  const double reg_weight = 0.05;
  const double reg = mlp.AddDropoutRegulariser(reg_weight);
  EXPECT_LT(reg, 0.0) << "negative entropy term";
  for (Parameter& p : mlp.parameters()) {
    const Matrix analytic = *p.grad;
    const bool logit = p.name.find("dropout_logit") != std::string::npos;
    std::function<double()> f = loss;
    if (logit) {
      f = [&] {
        double r = loss();
        for (int l = 0; l < mlp.num_layers(); ++l) {
          const double q = mlp.dropout_rate(l), k = mlp.layer(l).in_features();
          r += reg_weight * k * (q * std::log(q) + (1 - q) * std::log(1 - q));
        }
        return r;
      };
    }
    const Matrix numeric = NumericalGradient(f, *p.value, 1e-3f);
    EXPECT_LE(MaxScaledError(analytic, numeric, 5e-3, 2e-2), 1.0)
        << p.name << " analytic " << analytic(0, 0) << " numeric " << numeric(0, 0);
  }
  EXPECT_NEAR(mlp.dropout_rate(0), 0.2f, 1e-6f);
}

// Relaxed masks: z > 1/2 (a "drop") with probability exactly p, mean mask about 1, and at
// t = 0.1 most entries near 0 or 1/(1-p).
TEST(NnMlpTest, ConcreteMasksAreUnbiasedAndNearlyBinary) {
  Rng rng(3);
  Matrix mask(400, 100);
  SampleConcreteMask(0.2f, 0.1f, rng, mask);
  EXPECT_NEAR(mask.mean(), 1.0, 0.02);
  const double dropped = (mask.array() < 0.5f / 0.8f).cast<double>().mean();
  EXPECT_NEAR(dropped, 0.2, 0.01);
  const double binary = ((mask.array() < 0.1f) || (mask.array() > 1.15f)).cast<double>().mean();
  EXPECT_GT(binary, 0.8);
}

}  // namespace
}  // namespace bdrl::nn
