#include "common/nn/layers.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "common/nn/gemm.h"

namespace bdrl::nn {

// ---------------------------------------------------------------------------------------------
// Linear

Linear::Linear(int in_features, int out_features)
    : weight_(Matrix::Zero(in_features, out_features)),
      bias_(Matrix::Zero(1, out_features)),
      grad_weight_(Matrix::Zero(in_features, out_features)),
      grad_bias_(Matrix::Zero(1, out_features)) {}

void Linear::Forward(const ConstMatrixRef& x, MatrixRef y) const {
  y.rowwise() = bias_.row(0);
  Gemm(x, Op::kNone, weight_, Op::kNone, y, 1.0f, 1.0f);
}

void Linear::AccumulateParamGrads(const ConstMatrixRef& x, const ConstMatrixRef& dy,
                                  bool accumulate) {
  Gemm(x, Op::kTranspose, dy, Op::kNone, grad_weight_, 1.0f, accumulate ? 1.0f : 0.0f);
  if (accumulate) {
    grad_bias_.noalias() += dy.colwise().sum();
  } else {
    grad_bias_.noalias() = dy.colwise().sum();
  }
}

void Linear::InputGrad(const ConstMatrixRef& dy, MatrixRef dx, int from_col) const {
  const Index rows = weight_.rows() - from_col;
  Gemm(dy, Op::kNone, weight_.bottomRows(rows), Op::kTranspose, dx);
}

std::vector<Parameter> Linear::parameters(const std::string& prefix) {
  return {{prefix + "weight", &weight_, &grad_weight_}, {prefix + "bias", &bias_, &grad_bias_}};
}

// ---------------------------------------------------------------------------------------------
// Activations

void ApplyActivation(Activation activation, MatrixRef y) {
  switch (activation) {
    case Activation::kIdentity:
      return;
    case Activation::kRelu:
      y = y.cwiseMax(0.0f);
      return;
    case Activation::kTanh:
      y = y.array().tanh().matrix();
      return;
  }
}

void AddBiasAndActivate(const ConstMatrixRef& bias, Activation activation, MatrixRef y) {
  const auto b = bias.row(0);
  switch (activation) {
    case Activation::kIdentity:
      y.rowwise() += b;
      return;
    case Activation::kRelu:
      y = (y.rowwise() + b).cwiseMax(0.0f);
      return;
    case Activation::kTanh:
      y = (y.rowwise() + b).array().tanh().matrix();
      return;
  }
}

void ActivationBackward(Activation activation, const ConstMatrixRef& y, MatrixRef grad) {
  switch (activation) {
    case Activation::kIdentity:
      return;
    case Activation::kRelu:  // f'(z) = [z > 0] = [y > 0]
      grad = (y.array() > 0.0f).select(grad, 0.0f);
      return;
    case Activation::kTanh:  // f'(z) = 1 - tanh(z)^2 = 1 - y^2
      grad.array() *= 1.0f - y.array().square();
      return;
  }
}

// ---------------------------------------------------------------------------------------------
// Dropout

void SampleDropoutMask(float p, Rng& rng, MatrixRef mask) {
  if (!(p >= 0.0f && p < 1.0f)) {
    throw std::invalid_argument("SampleDropoutMask: p must be in [0, 1), got " + std::to_string(p));
  }
  const float keep_scale = 1.0f / (1.0f - p);
  for (Index r = 0; r < mask.rows(); ++r) {
    for (Index c = 0; c < mask.cols(); ++c) {
      mask(r, c) = UniformFloat(rng) < p ? 0.0f : keep_scale;
    }
  }
}

void SampleConcreteMask(float p, float temperature, Rng& rng, MatrixRef mask) {
  if (!(p > 0.0f && p < 1.0f) || !(temperature > 0.0f)) {
    throw std::invalid_argument("SampleConcreteMask: p must be in (0, 1) and t > 0");
  }
  const float logit_p = std::log(p) - std::log1p(-p), keep_scale = 1.0f / (1.0f - p);
  // The uniform draws in row order (the stream), then the relaxation on the whole matrix with
  // Eigen's vectorised log and logistic: scalar libm calls made this most of a request's time.
  for (Index r = 0; r < mask.rows(); ++r) {
    for (Index c = 0; c < mask.cols(); ++c) {
      mask(r, c) = std::clamp(UniformFloat(rng), 1e-7f, 1.0f - 1e-7f);
    }
  }
  // z = sigmoid((logit p + log u - log(1 - u)) / t) and the kept fraction (1 - z) / (1 - p),
  // with 1 - sigmoid(x) = sigmoid(-x).
  auto u = mask.array();
  u = keep_scale * (-(logit_p + u.log() - (1.0f - u).log()) / temperature).logistic();
}

void ApplyDropout(const ConstMatrixRef& mask, const ConstMatrixRef& x, MatrixRef y) {
  y = x.cwiseProduct(mask);
}

}  // namespace bdrl::nn
