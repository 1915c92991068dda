// Adam against Algorithm 1 computed by hand, gradient clipping and target updates.

#include <gtest/gtest.h>

#include <cmath>

#include "common/nn/optim.h"

namespace bdrl::nn {
namespace {

// Kingma & Ba 2015, Algorithm 1, in double.
struct ReferenceAdam {
  double lr, b1 = 0.9, b2 = 0.999, eps = 1e-8, wd = 0.0;
  double m = 0.0, v = 0.0;
  int t = 0;
  double Step(double theta, double g) {
    g += wd * theta;
    ++t;
    m = b1 * m + (1.0 - b1) * g;
    v = b2 * v + (1.0 - b2) * g * g;
    const double m_hat = m / (1.0 - std::pow(b1, t));
    const double v_hat = v / (1.0 - std::pow(b2, t));
    return theta - lr * m_hat / (std::sqrt(v_hat) + eps);
  }
};

void CheckAdam(float weight_decay) {
  Matrix value(1, 3), grad(1, 3);
  value << 1.0f, -2.0f, 0.5f;
  Adam adam({{"w", &value, &grad}}, {0.1f, 0.9f, 0.999f, 1e-8f, weight_decay});
  std::vector<ReferenceAdam> ref(3, ReferenceAdam{0.1});
  std::vector<double> theta = {1.0, -2.0, 0.5};
  const float grads[3][3] = {{0.5f, -1.0f, 0.0f}, {0.1f, 0.2f, -3.0f}, {-0.4f, 0.0f, 1e-3f}};
  for (const auto& g : grads) {
    grad << g[0], g[1], g[2];
    adam.Step();
    for (int j = 0; j < 3; ++j) {
      ref[j].wd = weight_decay;
      theta[j] = ref[j].Step(theta[j], g[j]);
      EXPECT_NEAR(value(0, j), theta[j], 1e-6) << "step " << adam.step_count() << " entry " << j;
    }
  }
  EXPECT_EQ(adam.step_count(), 3);
}

TEST(NnAdamTest, MatchesHandComputedSteps) { CheckAdam(0.0f); }
TEST(NnAdamTest, MatchesHandComputedStepsWithWeightDecay) { CheckAdam(0.01f); }

TEST(NnAdamTest, FirstStepMovesEachWeightByAboutTheLearningRate) {
  Matrix value = Matrix::Zero(1, 2), grad(1, 2);
  grad << 3.0f, -1e-4f;
  Adam adam({{"w", &value, &grad}}, {0.01f});
  adam.Step();  // m_hat / sqrt(v_hat) = sign(g) on step 1
  EXPECT_NEAR(value(0, 0), -0.01f, 1e-7f);
  EXPECT_NEAR(value(0, 1), 0.01f, 1e-6f);
  adam.ZeroGrad();
  EXPECT_TRUE((grad.array() == 0.0f).all());
}

TEST(NnClipTest, ScalesJointNormDownOnly) {
  Matrix a = Matrix::Zero(1, 2), ga(1, 2), b = Matrix::Zero(1, 1), gb(1, 1);
  ga << 3.0f, 4.0f;
  gb << 12.0f;
  const std::vector<Parameter> params = {{"a", &a, &ga}, {"b", &b, &gb}};
  EXPECT_NEAR(GradNorm(params), 13.0, 1e-9);
  EXPECT_NEAR(ClipGradNorm(params, 100.0f), 13.0f, 1e-5f);
  EXPECT_EQ(ga(0, 0), 3.0f);  // under the limit: unchanged
  EXPECT_NEAR(ClipGradNorm(params, 6.5f), 13.0f, 1e-5f);
  EXPECT_NEAR(GradNorm(params), 6.5, 1e-5);
  EXPECT_NEAR(ga(0, 1), 2.0f, 1e-6f);
  EXPECT_NEAR(gb(0, 0), 6.0f, 1e-6f);
}

TEST(NnTargetUpdateTest, SoftAndHardUpdates) {
  Matrix t = Matrix::Zero(2, 2), s = Matrix::Ones(2, 2), g1(2, 2), g2(2, 2);
  const std::vector<Parameter> target = {{"w", &t, &g1}}, source = {{"w", &s, &g2}};
  SoftUpdate(target, source, 0.005f);
  EXPECT_TRUE(((t.array() - 0.005f).abs() < 1e-7f).all());
  SoftUpdate(target, source, 1.0f);
  EXPECT_EQ(t, s);
  Matrix other = Matrix::Zero(3, 2), g3(3, 2);
  EXPECT_THROW(SoftUpdate({{"w", &other, &g3}}, source, 0.5f), std::invalid_argument);
  t.setZero();
  HardUpdate(target, source);
  EXPECT_EQ(t, s);
}

}  // namespace
}  // namespace bdrl::nn
