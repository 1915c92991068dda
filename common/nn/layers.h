#pragma once

// Layers on batch-major views (rows = samples).
//
//   Linear      y = x W + b          W: (in x out), b: (1 x out)
//   Activation  y = f(z) in place    identity, ReLU, tanh; backward uses the output y
//   Dropout     y = x .* mask        mask entries 0 or 1/(1-p) (inverted dropout)

#include "common/nn/rng.h"
#include "common/nn/tensor.h"

namespace bdrl::nn {

enum class Activation { kIdentity, kRelu, kTanh };

/// A fully connected layer with its parameter gradients.
class Linear {
 public:
  Linear(int in_features, int out_features);

  int in_features() const { return static_cast<int>(weight_.rows()); }
  int out_features() const { return static_cast<int>(weight_.cols()); }

  Matrix& weight() { return weight_; }
  const Matrix& weight() const { return weight_; }
  Matrix& bias() { return bias_; }
  const Matrix& bias() const { return bias_; }
  Matrix& grad_weight() { return grad_weight_; }
  Matrix& grad_bias() { return grad_bias_; }

  /// y = x W + b (bias broadcast first, then one accumulating GEMM).
  void Forward(const ConstMatrixRef& x, MatrixRef y) const;

  /// dW (+)= x^T dy and db (+)= column sums of dy; `accumulate` adds instead of overwriting.
  void AccumulateParamGrads(const ConstMatrixRef& x, const ConstMatrixRef& dy, bool accumulate);

  /// dx = dy W^T restricted to input columns [from_col, in): dx has in - from_col columns.
  void InputGrad(const ConstMatrixRef& dy, MatrixRef dx, int from_col = 0) const;

  /// Parameters named <prefix>weight and <prefix>bias.
  std::vector<Parameter> parameters(const std::string& prefix);

 private:
  Matrix weight_;
  Matrix bias_;
  Matrix grad_weight_;
  Matrix grad_bias_;
};

/// y = f(y) in place.
void ApplyActivation(Activation activation, MatrixRef y);

/// y = f(y + b) in place, b broadcast over rows.
void AddBiasAndActivate(const ConstMatrixRef& bias, Activation activation, MatrixRef y);

/// dz = dy .* f'(z) in place on `grad`, with f' written through the output y = f(z).
void ActivationBackward(Activation activation, const ConstMatrixRef& y, MatrixRef grad);

/// Fills `mask` with 0 (probability p) or 1/(1-p); p in [0, 1).
/// @throws std::invalid_argument if p is outside [0, 1).
void SampleDropoutMask(float p, Rng& rng, MatrixRef mask);
/// Relaxed Bernoulli (concrete) dropout mask (Gal, Hron & Kendall 2017):
/// z = sigmoid((logit p + logit u) / t), mask = (1 - z) / (1 - p), u ~ U(0, 1).
void SampleConcreteMask(float p, float temperature, Rng& rng, MatrixRef mask);

/// y = x .* mask; the backward pass is the same product on the gradient.
void ApplyDropout(const ConstMatrixRef& mask, const ConstMatrixRef& x, MatrixRef y);

}  // namespace bdrl::nn
