#include "common/nn/optim.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace bdrl::nn {
namespace {

void CheckPairs(const std::vector<Parameter>& target, const std::vector<Parameter>& source,
                const char* what) {
  if (target.size() != source.size()) {
    throw std::invalid_argument(std::string(what) + ": parameter lists differ in length");
  }
  for (std::size_t i = 0; i < target.size(); ++i) {
    if (target[i].value->rows() != source[i].value->rows() ||
        target[i].value->cols() != source[i].value->cols()) {
      throw std::invalid_argument(std::string(what) + ": shape mismatch at " + source[i].name);
    }
  }
}

}  // namespace

Adam::Adam(std::vector<Parameter> params, AdamConfig config)
    : params_(std::move(params)), config_(config) {
  for (const Parameter& p : params_) {
    m_.push_back(Matrix::Zero(p.value->rows(), p.value->cols()));
    v_.push_back(Matrix::Zero(p.value->rows(), p.value->cols()));
  }
}

void Adam::Step() {
  ++step_;
  const double t = static_cast<double>(step_);
  const float b1 = config_.beta1;
  const float b2 = config_.beta2;
  // Bias corrections 1 - beta^t (Algorithm 1), folded into the step size and the denominator.
  const auto bc1 = static_cast<float>(1.0 - std::pow(static_cast<double>(b1), t));
  const auto bc2_sqrt = static_cast<float>(std::sqrt(1.0 - std::pow(static_cast<double>(b2), t)));
  const float step_size = config_.lr / bc1;
  const float eps = config_.eps;
  const float wd = config_.weight_decay;
  // Chunks small enough for L1, so the three passes below read each tensor from memory once.
  constexpr Index kChunk = 2048;
  for (std::size_t i = 0; i < params_.size(); ++i) {
    const Index size = params_[i].value->size();
    for (Index begin = 0; begin < size; begin += kChunk) {
      const Index len = std::min(kChunk, size - begin);
      auto theta = Eigen::Map<Eigen::ArrayXf>(params_[i].value->data() + begin, len);
      auto g = Eigen::Map<const Eigen::ArrayXf>(params_[i].grad->data() + begin, len);
      auto m = Eigen::Map<Eigen::ArrayXf>(m_[i].data() + begin, len);
      auto v = Eigen::Map<Eigen::ArrayXf>(v_[i].data() + begin, len);
      if (wd != 0.0f) {
        m = b1 * m + (1.0f - b1) * (g + wd * theta);
        v = b2 * v + (1.0f - b2) * (g + wd * theta).square();
      } else {
        m = b1 * m + (1.0f - b1) * g;           // m_t = beta1 m_{t-1} + (1 - beta1) g_t
        v = b2 * v + (1.0f - b2) * g.square();  // v_t = beta2 v_{t-1} + (1 - beta2) g_t^2
      }
      // theta_t = theta_{t-1} - alpha m_hat_t / (sqrt(v_hat_t) + eps)
      theta -= step_size * m / (v.sqrt() / bc2_sqrt + eps);
    }
  }
}

void Adam::ZeroGrad() {
  for (const Parameter& p : params_) p.grad->setZero();
}

std::vector<NamedTensor> Adam::state(const std::string& prefix) {
  std::vector<NamedTensor> out{NamedTensor::Int64(prefix + "step", &step_)};
  for (std::size_t i = 0; i < params_.size(); ++i) {
    out.push_back({prefix + params_[i].name + ".m", &m_[i]});
    out.push_back({prefix + params_[i].name + ".v", &v_[i]});
  }
  return out;
}

double GradNorm(const std::vector<Parameter>& params) {
  double sum = 0.0;
  for (const Parameter& p : params) sum += p.grad->cast<double>().squaredNorm();
  return std::sqrt(sum);
}

float ClipGradNorm(const std::vector<Parameter>& params, float max_norm) {
  const double norm = GradNorm(params);
  const double scale = static_cast<double>(max_norm) / (norm + 1e-6);
  if (scale < 1.0) {
    for (const Parameter& p : params) *p.grad *= static_cast<float>(scale);
  }
  return static_cast<float>(norm);
}

void SoftUpdate(const std::vector<Parameter>& target, const std::vector<Parameter>& source,
                float tau) {
  CheckPairs(target, source, "SoftUpdate");
  for (std::size_t i = 0; i < target.size(); ++i) {
    *target[i].value = (1.0f - tau) * *target[i].value + tau * *source[i].value;
  }
}

void HardUpdate(const std::vector<Parameter>& target, const std::vector<Parameter>& source) {
  CheckPairs(target, source, "HardUpdate");
  for (std::size_t i = 0; i < target.size(); ++i) *target[i].value = *source[i].value;
}

}  // namespace bdrl::nn
