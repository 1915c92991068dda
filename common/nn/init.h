#pragma once

// Weight initialisations (all draws from the caller's Rng, layer by layer, W before b).
//
//   PyTorch default  W, b ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in))   (kaiming_uniform, a = sqrt(5))
//   Orthogonal       W = gain * Q of a Gaussian matrix, b = 0      (Saxe et al. 2014; PPO)
//   Xavier uniform   W ~ U(-g sqrt(6/(fan_in+fan_out)), +...), b = 0   (Glorot & Bengio 2010)

#include "common/nn/layers.h"
#include "common/nn/mlp.h"
#include "common/nn/rng.h"

namespace bdrl::nn {

void InitPyTorchDefault(Linear& layer, Rng& rng);
void InitOrthogonal(Linear& layer, float gain, Rng& rng);
void InitXavierUniform(Linear& layer, float gain, Rng& rng);

/// PyTorch default initialisation of every layer.
void InitPyTorchDefault(Mlp& mlp, Rng& rng);

/// Orthogonal initialisation: `hidden_gain` for all layers but the last, `output_gain` for it
/// (PPO: sqrt(2) and 0.01 for the policy head, 1.0 for the value head).
void InitOrthogonal(Mlp& mlp, float hidden_gain, float output_gain, Rng& rng);

/// Xavier-uniform initialisation of every layer with one gain.
void InitXavierUniform(Mlp& mlp, float gain, Rng& rng);

}  // namespace bdrl::nn
