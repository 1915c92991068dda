#include "common/nn/tensor.h"

#include <cmath>

#include "common/nn/rng.h"

namespace bdrl::nn {

std::vector<NamedTensor> ValuesOf(const std::vector<Parameter>& params) {
  std::vector<NamedTensor> out;
  out.reserve(params.size());
  for (const Parameter& p : params) out.push_back({p.name, p.value});
  return out;
}

MatrixMap Workspace::View(Index rows, Index cols) {
  const auto size = static_cast<std::size_t>(rows * cols);
  if (data_.size() < size) data_.resize(size);
  return MatrixMap(data_.data(), rows, cols);
}

ConstMatrixMap Workspace::View(Index rows, Index cols) const {
  eigen_assert(data_.size() >= static_cast<std::size_t>(rows * cols));
  return ConstMatrixMap(data_.data(), rows, cols);
}

double StandardNormal(Rng& rng) {
  constexpr double kTwoPi = 6.283185307179586476925;
  const double u1 = (static_cast<double>(rng() >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]
  const double u2 = static_cast<double>(rng() >> 11) * 0x1.0p-53;          // [0, 1)
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
}

}  // namespace bdrl::nn
