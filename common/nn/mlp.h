#pragma once

// Multi-layer perceptron: Linear layers with an activation between them, optional dropout on
// the input of every weight layer ("dropout before the weight layers", Gal & Ghahramani 2016).
//
//   x -> [dropout] -> Linear_0 -> f -> [dropout] -> Linear_1 -> f ... -> Linear_{L-1} -> f_out
//
// Forward caches what backward needs (the layer inputs, the post-activation outputs and the
// masks); buffers are sized for the largest batch seen, so later passes do not allocate.
// Monte-Carlo dropout with T samples of one input: repeat the input T times as rows and pass
// T-row masks to ForwardWithMasks; the T passes are then one batched product per layer.
//
// Concrete dropout (Gal, Hron & Kendall 2017): with concrete_dropout the rate of every layer
// is learned. p_l = sigmoid(rho_l); masks are the relaxed Bernoulli
//   z = sigmoid((log p - log(1-p) + log u - log(1-u)) / t),  mask = (1 - z) / (1 - p),
// and Backward also writes dL/drho_l. The caller adds the regulariser that keeps p from
// collapsing (dropout_regulariser below); its weight falls as 1/N with the data, so the
// learned rates, and with them the MC-dropout (epistemic) variance, shrink as data grows.

#include "common/nn/layers.h"
#include "common/nn/rng.h"
#include "common/nn/tensor.h"

namespace bdrl::nn {

struct MlpConfig {
  std::vector<int> layer_sizes;                          // [in, hidden..., out], >= 2 entries
  Activation hidden_activation = Activation::kRelu;      // after every layer but the last
  Activation output_activation = Activation::kIdentity;  // after the last layer
  float dropout = 0.0f;               // dropout probability before every weight layer; 0 = none
  bool concrete_dropout = false;      // learn each layer's rate, starting at `dropout`
  float concrete_temperature = 0.1f;  // t of the relaxed masks (Gal et al. 2017)
};

struct BackwardOptions {
  bool param_grads = true;      // compute dL/dW, dL/db (off: only propagate, e.g. SAC actor step)
  bool accumulate = false;      // add to the existing parameter gradients
  bool input_grad = false;      // compute dL/dx of the network input
  int input_grad_from_col = 0;  // only input columns [from, in) (e.g. the action of a critic)
  // Only these rows of the last forward pass (the others' gradient is zero, e.g. the critic
  // that is not the minimum in SAC's actor loss): d_out and input_grad then have rows->size()
  // rows, in this order. nullptr: all rows.
  const std::vector<Index>* rows = nullptr;
};

class Mlp {
 public:
  /// @throws std::invalid_argument on fewer than two sizes, a size < 1 or dropout outside [0,1).
  explicit Mlp(MlpConfig config);

  const MlpConfig& config() const { return config_; }
  int input_size() const { return config_.layer_sizes.front(); }
  int output_size() const { return config_.layer_sizes.back(); }
  int num_layers() const { return static_cast<int>(layers_.size()); }
  Linear& layer(int i) { return layers_[static_cast<std::size_t>(i)]; }
  const Linear& layer(int i) const { return layers_[static_cast<std::size_t>(i)]; }

  /// Forward pass with dropout off (evaluation). Returns the output (batch x out).
  /// @throws std::invalid_argument if x has the wrong number of columns.
  ConstMatrixMap Forward(const ConstMatrixRef& x);

  /// Forward pass with fresh dropout masks drawn from rng (identical to Forward if dropout = 0).
  ConstMatrixMap Forward(const ConstMatrixRef& x, Rng& rng);

  /// Forward pass with caller-supplied masks: masks[l] is (batch x layer_sizes[l]).
  /// @throws std::invalid_argument on a wrong mask count or shape.
  ConstMatrixMap ForwardWithMasks(const ConstMatrixRef& x, const std::vector<Matrix>& masks);

  /// Output of the last forward pass.
  ConstMatrixMap output() const;

  /// Mask applied to the input of layer l in the last forward pass (requires dropout on).
  ConstMatrixMap mask(int layer) const;

  /// Backpropagates dL/d(output) through the last forward pass.
  /// @throws std::invalid_argument if d_out is not (batch or rows->size()) x out, or a row index
  /// is out of range.
  void Backward(const ConstMatrixRef& d_out, const BackwardOptions& options = {});

  /// dL/dx from the last Backward with input_grad: rows x (in - input_grad_from_col).
  ConstMatrixMap input_grad() const;

  /// Parameters named <prefix>layer<i>.weight / .bias, in layer order, then (concrete
  /// dropout) <prefix>dropout_logit<i>.
  std::vector<Parameter> parameters(const std::string& prefix = "");

  /// Dropout rate before layer l: learned (concrete) or the configured one.
  float dropout_rate(int l) const;
  /// Concrete dropout: adds the gradient of weight * sum_l K_l (p_l log p_l + (1-p_l) log(1-p_l))
  /// (K_l = input size of layer l; the entropy term of Gal et al. 2017, Eq. 3, whose weight is
  /// 2 / (tau N)) to the logit gradients of the last Backward, and returns that term.
  double AddDropoutRegulariser(double weight);

 private:
  enum class MaskSource { kNone, kRng, kCaller };
  ConstMatrixMap Run(const ConstMatrixRef& x, MaskSource source, Rng* rng,
                     const std::vector<Matrix>* masks);
  ConstMatrixMap LayerInput(int l) const;
  int size(int i) const { return config_.layer_sizes[static_cast<std::size_t>(i)]; }
  Activation activation(int l) const;
  void Gather(const std::vector<Index>& rows, bool inputs);
  // dL/drho_l from dL/d(masked input) `dx` and the unmasked input of layer l.
  void DropoutLogitGrad(int l, const ConstMatrixRef& dx, const ConstMatrixRef& unmasked,
                        bool accumulate);

  struct Gathered {
    Workspace input, output, mask;
  };

  MlpConfig config_;
  std::vector<Linear> layers_;
  std::vector<Workspace> inputs_;   // layer inputs after dropout (layer 0: copy of x)
  std::vector<Workspace> outputs_;  // post-activation outputs
  std::vector<Workspace> masks_;
  Workspace grad_[2];  // ping-pong gradient buffers
  Workspace input_grad_;
  // Concrete dropout: one logit per layer (1 x 1 each, for the optimiser), its gradient, the
  // unmasked network input and a full-width layer-0 input gradient.
  std::vector<Matrix> dropout_logit_, dropout_logit_grad_;
  Workspace raw_input_, concrete_dx_;
  std::vector<Gathered> gathered_;  // row subsets for Backward with options.rows
  std::vector<const float*> bw_input_, bw_output_, bw_mask_;  // what Backward reads
  Index batch_ = 0;
  bool masked_ = false;
  Index input_grad_rows_ = 0;
  Index input_grad_cols_ = 0;
};

}  // namespace bdrl::nn
