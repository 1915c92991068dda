#include "common/nn/tanh_gaussian.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace bdrl::nn {
namespace {

constexpr float kHalfLogTwoPi = 0.91893853320467274178f;
constexpr float kLogTwo = 0.69314718055994530942f;

// Grows m to hold rows x cols without shrinking; storage is contiguous row-major.
template <typename M>
void Reserve(M& m, Index rows, Index cols) {
  if (m.size() < rows * cols) m.resize(rows, cols);
}

float Softplus(float x) { return x > 20.0f ? x : std::log1p(std::exp(x)); }

}  // namespace

TanhGaussian::TanhGaussian(float log_std_min, float log_std_max)
    : log_std_min_(log_std_min), log_std_max_(log_std_max) {
  if (!(log_std_min < log_std_max)) {
    throw std::invalid_argument("TanhGaussian: log_std_min must be below log_std_max");
  }
}

float TanhGaussian::LogOneMinusTanhSquared(float u) {
  return 2.0f * (kLogTwo - u - Softplus(-2.0f * u));
}

void TanhGaussian::Sample(const ConstMatrixRef& mu, const ConstMatrixRef& raw_log_std, Rng& rng) {
  Reserve(eps_, mu.rows(), mu.cols());
  MatrixMap eps(eps_.data(), mu.rows(), mu.cols());
  for (Index r = 0; r < eps.rows(); ++r) {
    for (Index c = 0; c < eps.cols(); ++c) eps(r, c) = static_cast<float>(StandardNormal(rng));
  }
  SampleWithNoise(mu, raw_log_std, eps);
}

void TanhGaussian::SampleWithNoise(const ConstMatrixRef& mu, const ConstMatrixRef& raw_log_std,
                                   const ConstMatrixRef& eps) {
  if (raw_log_std.rows() != mu.rows() || raw_log_std.cols() != mu.cols() ||
      eps.rows() != mu.rows() || eps.cols() != mu.cols()) {
    throw std::invalid_argument("TanhGaussian::SampleWithNoise: mu, log_std and eps must match");
  }
  rows_ = mu.rows();
  cols_ = mu.cols();
  Reserve(eps_, rows_, cols_);
  Reserve(u_, rows_, cols_);
  Reserve(action_, rows_, cols_);
  Reserve(std_, rows_, cols_);
  Reserve(log_prob_, rows_, 1);
  if (clamped_.size() < rows_ * cols_) clamped_.resize(rows_, cols_);
  const bool own_eps = eps.data() == eps_.data();
  for (Index r = 0; r < rows_; ++r) {
    double log_prob = 0.0;
    for (Index c = 0; c < cols_; ++c) {
      const Index i = r * cols_ + c;
      const float raw = raw_log_std(r, c);
      const float log_std = std::min(std::max(raw, log_std_min_), log_std_max_);
      const float e = eps(r, c);
      if (!own_eps) eps_.data()[i] = e;
      clamped_.data()[i] = raw < log_std_min_ || raw > log_std_max_;
      std_.data()[i] = std::exp(log_std);
      const float u = mu(r, c) + std_.data()[i] * e;  // Eq. 11
      u_.data()[i] = u;
      action_.data()[i] = std::tanh(u);
      // Eq. 21: Gaussian log-density of u minus the tanh Jacobian term.
      log_prob += -0.5f * e * e - log_std - kHalfLogTwoPi - LogOneMinusTanhSquared(u);
    }
    log_prob_.data()[r] = static_cast<float>(log_prob);
  }
}

void TanhGaussian::Backward(const ConstMatrixRef& grad_action, const ConstMatrixRef& grad_log_prob,
                            MatrixRef grad_mu, MatrixRef grad_raw_log_std) const {
  if (grad_action.rows() != rows_ || grad_action.cols() != cols_ || grad_log_prob.rows() != rows_ ||
      grad_log_prob.cols() != 1 || grad_mu.rows() != rows_ || grad_mu.cols() != cols_ ||
      grad_raw_log_std.rows() != rows_ || grad_raw_log_std.cols() != cols_) {
    throw std::invalid_argument("TanhGaussian::Backward: shapes do not match the last sample");
  }
  for (Index r = 0; r < rows_; ++r) {
    const float g_lp = grad_log_prob(r, 0);
    for (Index c = 0; c < cols_; ++c) {
      const Index i = r * cols_ + c;
      const float a = action_.data()[i];
      const float g_u = grad_action(r, c) * (1.0f - a * a) + g_lp * 2.0f * a;
      grad_mu(r, c) = g_u;
      grad_raw_log_std(r, c) =
          clamped_.data()[i] ? 0.0f : g_u * std_.data()[i] * eps_.data()[i] - g_lp;
    }
  }
}

void TanhGaussian::MeanAction(const ConstMatrixRef& mu, MatrixRef action) {
  action = mu.array().tanh().matrix();
}

}  // namespace bdrl::nn
