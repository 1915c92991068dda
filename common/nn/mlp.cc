#include "common/nn/mlp.h"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace bdrl::nn {
namespace {

std::string Shape(Index rows, Index cols) {
  return std::to_string(rows) + "x" + std::to_string(cols);
}

}  // namespace

Mlp::Mlp(MlpConfig config) : config_(std::move(config)) {
  const auto& sizes = config_.layer_sizes;
  if (sizes.size() < 2) throw std::invalid_argument("Mlp: need at least input and output sizes");
  for (int s : sizes) {
    if (s < 1) throw std::invalid_argument("Mlp: layer size " + std::to_string(s) + " < 1");
  }
  if (!(config_.dropout >= 0.0f && config_.dropout < 1.0f)) {
    throw std::invalid_argument("Mlp: dropout must be in [0, 1)");
  }
  const std::size_t n = sizes.size() - 1;
  for (std::size_t l = 0; l < n; ++l) layers_.emplace_back(sizes[l], sizes[l + 1]);
  inputs_.resize(n);
  outputs_.resize(n);
  masks_.resize(n);
  gathered_.resize(n);
  bw_input_.resize(n);
  bw_output_.resize(n);
  bw_mask_.resize(n);
  if (config_.concrete_dropout) {
    if (!(config_.dropout > 0.0f && config_.dropout < 0.5f)) {
      throw std::invalid_argument("Mlp: concrete dropout needs an initial rate in (0, 0.5)");
    }
    if (!(config_.concrete_temperature > 0.0f)) {
      throw std::invalid_argument("Mlp: concrete_temperature must be > 0");
    }
    const float rho = std::log(config_.dropout / (1.0f - config_.dropout));
    dropout_logit_.assign(n, Matrix::Constant(1, 1, rho));
    dropout_logit_grad_.assign(n, Matrix::Zero(1, 1));
  }
}

float Mlp::dropout_rate(int l) const {
  if (!config_.concrete_dropout) return config_.dropout;
  return 1.0f / (1.0f + std::exp(-dropout_logit_[static_cast<std::size_t>(l)](0, 0)));
}

double Mlp::AddDropoutRegulariser(double weight) {
  if (!config_.concrete_dropout) return 0.0;
  double value = 0.0;
  for (int l = 0; l < num_layers(); ++l) {
    const double p = dropout_rate(l), k = size(l);
    value += weight * k * (p * std::log(p) + (1.0 - p) * std::log(1.0 - p));
    // d/drho = d/dp * p (1 - p), d/dp = K (log p - log(1 - p))
    dropout_logit_grad_[static_cast<std::size_t>(l)](0, 0) +=
        static_cast<float>(weight * k * (std::log(p) - std::log(1.0 - p)) * p * (1.0 - p));
  }
  return value;
}

void Mlp::DropoutLogitGrad(int l, const ConstMatrixRef& dx, const ConstMatrixRef& unmasked,
                           bool accumulate) {
  const float p = dropout_rate(l), t = config_.concrete_temperature, q = 1.0f - p;
  const ConstMatrixMap m = mask(l);
  // z = 1 - mask (1 - p); dmask/dp = (1 - z) / q^2 - z (1 - z) / (t p q^2).
  double sum = 0.0;
  for (Index r = 0; r < dx.rows(); ++r) {
    for (Index c = 0; c < dx.cols(); ++c) {
      const float z = 1.0f - m(r, c) * q;
      const float dmask_dp = (1.0f - z) / (q * q) - z * (1.0f - z) / (t * p * q * q);
      sum += static_cast<double>(dx(r, c)) * unmasked(r, c) * dmask_dp;
    }
  }
  float& g = dropout_logit_grad_[static_cast<std::size_t>(l)](0, 0);
  const float grad = static_cast<float>(sum) * p * q;
  g = accumulate ? g + grad : grad;
}

Activation Mlp::activation(int l) const {
  return l + 1 == num_layers() ? config_.output_activation : config_.hidden_activation;
}

ConstMatrixMap Mlp::Forward(const ConstMatrixRef& x) {
  return Run(x, MaskSource::kNone, nullptr, nullptr);
}

ConstMatrixMap Mlp::Forward(const ConstMatrixRef& x, Rng& rng) {
  return Run(x, config_.dropout > 0.0f ? MaskSource::kRng : MaskSource::kNone, &rng, nullptr);
}

ConstMatrixMap Mlp::ForwardWithMasks(const ConstMatrixRef& x, const std::vector<Matrix>& masks) {
  if (masks.size() != layers_.size()) {
    throw std::invalid_argument("Mlp::ForwardWithMasks: " + std::to_string(masks.size()) +
                                " masks for " + std::to_string(layers_.size()) + " layers");
  }
  for (int l = 0; l < num_layers(); ++l) {
    const Matrix& m = masks[static_cast<std::size_t>(l)];
    if (m.rows() != x.rows() || m.cols() != size(l)) {
      throw std::invalid_argument("Mlp::ForwardWithMasks: mask " + std::to_string(l) + " is " +
                                  Shape(m.rows(), m.cols()) + ", expected " +
                                  Shape(x.rows(), size(l)));
    }
  }
  return Run(x, MaskSource::kCaller, nullptr, &masks);
}

ConstMatrixMap Mlp::Run(const ConstMatrixRef& x, MaskSource source, Rng* rng,
                        const std::vector<Matrix>* masks) {
  if (x.cols() != input_size()) {
    throw std::invalid_argument("Mlp::Forward: input has " + std::to_string(x.cols()) +
                                " columns, expected " + std::to_string(input_size()));
  }
  batch_ = x.rows();
  masked_ = source != MaskSource::kNone;
  for (int l = 0; l < num_layers(); ++l) {
    const auto i = static_cast<std::size_t>(l);
    if (masked_) {
      MatrixMap mask = masks_[i].View(batch_, size(l));
      if (source == MaskSource::kRng && config_.concrete_dropout) {
        SampleConcreteMask(dropout_rate(l), config_.concrete_temperature, *rng, mask);
      } else if (source == MaskSource::kRng) {
        SampleDropoutMask(config_.dropout, *rng, mask);
      } else {
        mask = (*masks)[i];
      }
      MatrixMap in = inputs_[i].View(batch_, size(l));
      if (l == 0) {
        if (config_.concrete_dropout) raw_input_.View(batch_, size(0)) = x;
        ApplyDropout(mask, x, in);
      } else {
        ApplyDropout(mask, outputs_[i - 1].View(batch_, size(l)), in);
      }
    } else if (l == 0) {
      inputs_[0].View(batch_, size(0)) = x;
    }
    MatrixMap y = outputs_[i].View(batch_, size(l + 1));
    layers_[i].Forward(LayerInput(l), y);
    ApplyActivation(activation(l), y);
  }
  return output();
}

ConstMatrixMap Mlp::LayerInput(int l) const {
  const auto i = static_cast<std::size_t>(l);
  if (l == 0 || masked_) return std::as_const(inputs_[i]).View(batch_, size(l));
  return std::as_const(outputs_[i - 1]).View(batch_, size(l));
}

ConstMatrixMap Mlp::output() const {
  return std::as_const(outputs_.back()).View(batch_, output_size());
}

ConstMatrixMap Mlp::mask(int layer) const {
  if (!masked_) throw std::logic_error("Mlp::mask: the last forward pass used no dropout");
  return masks_[static_cast<std::size_t>(layer)].View(batch_, size(layer));
}

void Mlp::Backward(const ConstMatrixRef& d_out, const BackwardOptions& options) {
  const std::vector<Index>* rows = options.rows;
  const Index n = rows != nullptr ? static_cast<Index>(rows->size()) : batch_;
  if (d_out.rows() != n || d_out.cols() != output_size()) {
    throw std::invalid_argument("Mlp::Backward: gradient is " + Shape(d_out.rows(), d_out.cols()) +
                                ", expected " + Shape(n, output_size()));
  }
  const int from = options.input_grad_from_col;
  if (from < 0 || from >= input_size()) {
    throw std::invalid_argument("Mlp::Backward: input_grad_from_col out of range");
  }
  const bool concrete = config_.concrete_dropout && masked_ && options.param_grads;
  if (concrete && rows != nullptr) {
    throw std::invalid_argument("Mlp::Backward: concrete dropout does not support row subsets");
  }
  if (rows != nullptr) {
    Gather(*rows, options.param_grads);
  } else {
    for (int l = 0; l < num_layers(); ++l) {
      const auto i = static_cast<std::size_t>(l);
      bw_input_[i] = LayerInput(l).data();
      bw_output_[i] = std::as_const(outputs_[i]).View(batch_, size(l + 1)).data();
      bw_mask_[i] = masked_ ? mask(l).data() : nullptr;
    }
  }
  auto view = [n](const float* p, int cols) { return ConstMatrixMap(p, n, cols); };
  const int last = num_layers() - 1;
  int cur = 0;
  MatrixMap g0 = grad_[cur].View(n, output_size());
  g0 = d_out;
  ActivationBackward(activation(last), view(bw_output_.back(), output_size()), g0);
  for (int l = last; l >= 0; --l) {
    const auto i = static_cast<std::size_t>(l);
    ConstMatrixMap g = std::as_const(grad_[cur]).View(n, size(l + 1));
    if (options.param_grads) {
      layers_[i].AccumulateParamGrads(view(bw_input_[i], size(l)), g, options.accumulate);
    }
    if (concrete && l == 0) {
      // The rate of the input layer needs dL/d(masked x) over every column.
      MatrixMap full = concrete_dx_.View(n, size(0));
      layers_[i].InputGrad(g, full, 0);
      DropoutLogitGrad(0, full, std::as_const(raw_input_).View(n, size(0)), options.accumulate);
      if (options.input_grad) {
        MatrixMap dx = input_grad_.View(n, size(0) - from);
        dx = full.rightCols(dx.cols()).cwiseProduct(mask(0).rightCols(dx.cols()));
        input_grad_rows_ = n;
        input_grad_cols_ = dx.cols();
      }
      break;
    }
    if (l == 0 && !options.input_grad) break;
    const int col0 = l == 0 ? from : 0;
    MatrixMap dx = l == 0 ? input_grad_.View(n, size(0) - col0) : grad_[1 - cur].View(n, size(l));
    layers_[i].InputGrad(g, dx, col0);
    if (concrete) DropoutLogitGrad(l, dx, view(bw_output_[i - 1], size(l)), options.accumulate);
    if (masked_) dx.array() *= view(bw_mask_[i], size(l)).rightCols(dx.cols()).array();
    if (l == 0) {
      input_grad_rows_ = n;
      input_grad_cols_ = dx.cols();
    } else {
      ActivationBackward(activation(l - 1), view(bw_output_[i - 1], size(l)), dx);
      cur = 1 - cur;
    }
  }
}

void Mlp::Gather(const std::vector<Index>& rows, bool inputs) {
  const auto n = static_cast<Index>(rows.size());
  for (Index r : rows) {
    if (r < 0 || r >= batch_) throw std::invalid_argument("Mlp::Backward: row index out of range");
  }
  auto gather = [&](ConstMatrixMap src, Workspace& dst) {
    MatrixMap out = dst.View(n, src.cols());
    for (Index k = 0; k < n; ++k) out.row(k) = src.row(rows[static_cast<std::size_t>(k)]);
    return out.data();
  };
  for (int l = 0; l < num_layers(); ++l) {
    const auto i = static_cast<std::size_t>(l);
    Gathered& g = gathered_[i];
    bw_output_[i] = gather(std::as_const(outputs_[i]).View(batch_, size(l + 1)), g.output);
    bw_input_[i] = inputs ? gather(LayerInput(l), g.input) : nullptr;
    bw_mask_[i] = masked_ ? gather(mask(l), g.mask) : nullptr;
  }
}

ConstMatrixMap Mlp::input_grad() const {
  return input_grad_.View(input_grad_rows_, input_grad_cols_);
}

std::vector<Parameter> Mlp::parameters(const std::string& prefix) {
  std::vector<Parameter> params;
  for (int l = 0; l < num_layers(); ++l) {
    for (Parameter& p : layer(l).parameters(prefix + "layer" + std::to_string(l) + ".")) {
      params.push_back(std::move(p));
    }
  }
  for (size_t l = 0; l < dropout_logit_.size(); ++l) {
    params.push_back({prefix + "dropout_logit" + std::to_string(l), &dropout_logit_[l],
                      &dropout_logit_grad_[l]});
  }
  return params;
}

}  // namespace bdrl::nn
