#pragma once

// Tanh-squashed diagonal Gaussian policy head for SAC (Haarnoja et al. 2018, arXiv 1801.01290).
//
//   log_std = clamp(raw, min, max)       gradient zero where clamped (as torch.clamp)
//   u = mu + exp(log_std) * eps           eps ~ N(0, I), reparameterisation (Eq. 11)
//   a = tanh(u)
//   log pi(a|s) = sum_k [ -eps_k^2 / 2 - log_std_k - log(2 pi) / 2 - log(1 - tanh(u_k)^2) ]
//                                         (Appendix C, Eq. 21)
// with log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)), stable for large |u|.
//
// Shapes: mu, raw log_std, eps, a and u are (batch x k); log_prob is (batch x 1).

#include "common/nn/rng.h"
#include "common/nn/tensor.h"

namespace bdrl::nn {

class TanhGaussian {
 public:
  /// SB3 clamps log_std to [-20, 2]; CleanRL squashes to [-5, 2].
  explicit TanhGaussian(float log_std_min = -20.0f, float log_std_max = 2.0f);

  /// Samples with noise eps drawn from rng.
  void Sample(const ConstMatrixRef& mu, const ConstMatrixRef& raw_log_std, Rng& rng);

  /// Samples with caller-supplied noise eps (tests, replays).
  /// @throws std::invalid_argument on mismatched shapes.
  void SampleWithNoise(const ConstMatrixRef& mu, const ConstMatrixRef& raw_log_std,
                       const ConstMatrixRef& eps);

  /// Given dL/da (batch x k) and dL/dlog_pi (batch x 1) for the last sample, writes dL/dmu and
  /// dL/d(raw log_std) through the reparameterised sample:
  ///   dlog_pi/du = 2 a, da/du = 1 - a^2, du/dmu = 1, du/dlog_std = std * eps,
  ///   dlog_pi/dlog_std (direct) = -1.
  void Backward(const ConstMatrixRef& grad_action, const ConstMatrixRef& grad_log_prob,
                MatrixRef grad_mu, MatrixRef grad_raw_log_std) const;

  ConstMatrixMap action() const { return view(action_); }
  ConstMatrixMap pre_tanh() const { return view(u_); }
  ConstMatrixMap log_prob() const { return ConstMatrixMap(log_prob_.data(), rows_, 1); }
  ConstMatrixMap noise() const { return view(eps_); }

  /// Deterministic action tanh(mu) (evaluation).
  static void MeanAction(const ConstMatrixRef& mu, MatrixRef action);

  /// log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)).
  static float LogOneMinusTanhSquared(float u);

 private:
  ConstMatrixMap view(const Matrix& m) const { return ConstMatrixMap(m.data(), rows_, cols_); }

  float log_std_min_;
  float log_std_max_;
  Index rows_ = 0;
  Index cols_ = 0;
  // Buffers keep their capacity; only the first rows_ x cols_ entries are in use.
  Matrix eps_, u_, action_, std_, log_prob_;
  Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> clamped_;
};

}  // namespace bdrl::nn
