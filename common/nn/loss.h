#pragma once

// Losses and their gradients. Each returns the loss and writes dL/d(input) into the grad
// arguments (same shape as the inputs, may not alias them). Means are over the batch (rows).

#include "common/nn/tensor.h"

namespace bdrl::nn {

/// L = mean over all elements of (pred - target)^2 (torch.nn.MSELoss).
float MseLoss(const ConstMatrixRef& pred, const ConstMatrixRef& target, MatrixRef grad);

/// L = mean over all elements of huber_delta(pred - target) (torch.nn.HuberLoss):
/// 0.5 d^2 for |d| <= delta, delta (|d| - 0.5 delta) beyond.
float HuberLoss(const ConstMatrixRef& pred, const ConstMatrixRef& target, float delta,
                MatrixRef grad);

/// Heteroscedastic Gaussian negative log-likelihood (Kendall & Gal 2017), constant dropped:
/// L = (1/B) sum_b w_b sum_k [ (y - mu)^2 / (2 exp(s)) + s / 2 ],  s = log sigma^2.
/// `weights` is (B x 1).
float GaussianNllLoss(const ConstMatrixRef& mu, const ConstMatrixRef& log_var,
                      const ConstMatrixRef& target, const ConstMatrixRef& weights,
                      MatrixRef grad_mu, MatrixRef grad_log_var);

/// As above with all weights 1.
float GaussianNllLoss(const ConstMatrixRef& mu, const ConstMatrixRef& log_var,
                      const ConstMatrixRef& target, MatrixRef grad_mu, MatrixRef grad_log_var);

/// Row-wise log softmax, stable (max subtracted). `out` may alias `logits`.
void LogSoftmax(const ConstMatrixRef& logits, MatrixRef out);

/// Cross-entropy with soft targets p (rows are distributions, e.g. a two-hot return target):
/// L = -(1/B) sum_b sum_i p_bi log softmax(z_b)_i;  dL/dz = (softmax(z) sum_i p_i - p) / B.
float SoftmaxCrossEntropy(const ConstMatrixRef& logits, const ConstMatrixRef& target_probs,
                          MatrixRef grad);

}  // namespace bdrl::nn
