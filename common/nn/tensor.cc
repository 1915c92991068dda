#include "common/nn/tensor.h"

#include <cmath>

#include "common/nn/rng.h"

namespace bdrl::nn {

const char* DTypeName(DType dtype) {
  switch (dtype) {
    case DType::kFloat32:
      return "float32";
    case DType::kInt64:
      return "int64";
    case DType::kUint64:
      return "uint64";
  }
  return "unknown";
}

NamedTensor NamedTensor::Int64(std::string entry_name, std::int64_t* values, std::size_t n) {
  NamedTensor t;
  t.name = std::move(entry_name);
  t.dtype = DType::kInt64;
  t.i64 = values;
  t.count = n;
  return t;
}

NamedTensor NamedTensor::Uint64(std::string entry_name, std::uint64_t* values, std::size_t n) {
  NamedTensor t;
  t.name = std::move(entry_name);
  t.dtype = DType::kUint64;
  t.u64 = values;
  t.count = n;
  return t;
}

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
