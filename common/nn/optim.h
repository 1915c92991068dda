#pragma once

// Optimisation: Adam, global gradient-norm clipping and Polyak target updates.

#include <cstdint>

#include "common/nn/tensor.h"

namespace bdrl::nn {

struct AdamConfig {
  float lr = 1e-3f;           // step size alpha
  float beta1 = 0.9f;         // first-moment decay
  float beta2 = 0.999f;       // second-moment decay
  float eps = 1e-8f;          // added to sqrt(v_hat)
  float weight_decay = 0.0f;  // L2 coefficient added to the gradient (as torch.optim.Adam)
};

/// Adam (Kingma & Ba 2015, Algorithm 1) in the bias-corrected form of torch.optim.Adam.
class Adam {
 public:
  /// Keeps pointers to the parameters' value and grad tensors; they must outlive the optimiser.
  Adam(std::vector<Parameter> params, AdamConfig config);

  /// One update from the current gradients.
  void Step();

  /// Sets every gradient to zero.
  void ZeroGrad();

  void set_lr(float lr) { config_.lr = lr; }
  const AdamConfig& config() const { return config_; }
  std::int64_t step_count() const { return step_; }

  /// Optimiser state for checkpoints: "<prefix>step" (an int64 entry of shape [1]) and
  /// "<prefix><param>.m" / ".v". The entries point at this optimiser's own state.
  std::vector<NamedTensor> state(const std::string& prefix = "adam.");

 private:
  std::vector<Parameter> params_;
  AdamConfig config_;
  std::vector<Matrix> m_;
  std::vector<Matrix> v_;
  std::int64_t step_ = 0;
};

/// Scales all gradients so that their joint L2 norm is at most max_norm (as
/// torch.nn.utils.clip_grad_norm_: factor max_norm / (norm + 1e-6) when norm > max_norm).
/// @return the norm before clipping.
float ClipGradNorm(const std::vector<Parameter>& params, float max_norm);

/// Joint L2 norm of all gradients (double accumulation).
double GradNorm(const std::vector<Parameter>& params);

/// Polyak update of target networks: target <- (1 - tau) * target + tau * source.
/// @throws std::invalid_argument if the lists differ in length or shapes.
void SoftUpdate(const std::vector<Parameter>& target, const std::vector<Parameter>& source,
                float tau);

/// target <- source for every parameter value (hard copy).
void HardUpdate(const std::vector<Parameter>& target, const std::vector<Parameter>& source);

}  // namespace bdrl::nn
