#pragma once

// Tensor types of bdrl::nn.
//
// Layout: every activation is batch-major, row-major float32: row b is sample b. A view of the
// first n rows of a buffer is then contiguous with the same stride, so one buffer sized for the
// largest batch serves every smaller batch without reallocating. Eigen's GEMM runs at the same
// speed for row- and column-major operands (it transposes the problem internally), so the layout
// costs nothing.
//
// A Linear weight is stored (in x out) so that y = x W + b needs no transpose.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace bdrl::nn {

using Index = Eigen::Index;
using Matrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using MatrixMap = Eigen::Map<Matrix>;
using ConstMatrixMap = Eigen::Map<const Matrix>;
// Refs accept a Matrix, a Map or a block of either (any outer stride, unit inner stride).
using MatrixRef = Eigen::Ref<Matrix>;
using ConstMatrixRef = Eigen::Ref<const Matrix>;

/// A trainable tensor: its value, its gradient (same shape) and a stable name used in files.
struct Parameter {
  std::string name;
  Matrix* value = nullptr;
  Matrix* grad = nullptr;
};

/// Element type of a tensor-file entry (the values are written to files: never renumber).
enum class DType : std::uint32_t { kFloat32 = 1, kInt64 = 2, kUint64 = 3 };
const char* DTypeName(DType dtype);  // "float32", "int64", "uint64"

/// A named entry for serialization: a float32 matrix (shape rows x cols), or `count` integers
/// (shape [count]) made by Int64 / Uint64. The values are not owned; a vector given to Int64 or
/// Uint64 must keep its size while the entry is in use.
struct NamedTensor {
  NamedTensor() = default;
  NamedTensor(std::string entry_name, Matrix* matrix)
      : name(std::move(entry_name)), tensor(matrix) {}
  static NamedTensor Int64(std::string entry_name, std::int64_t* values, std::size_t n = 1);
  static NamedTensor Int64(std::string entry_name, std::vector<std::int64_t>* values) {
    return Int64(std::move(entry_name), values->data(), values->size());
  }
  static NamedTensor Uint64(std::string entry_name, std::uint64_t* values, std::size_t n = 1);
  static NamedTensor Uint64(std::string entry_name, std::vector<std::uint64_t>* values) {
    return Uint64(std::move(entry_name), values->data(), values->size());
  }

  std::string name;
  DType dtype = DType::kFloat32;
  Matrix* tensor = nullptr;      // kFloat32
  std::int64_t* i64 = nullptr;   // kInt64
  std::uint64_t* u64 = nullptr;  // kUint64
  std::size_t count = 0;         // integer entries: number of values
};

/// The values of `params` as named tensors (for SaveTensors/LoadTensors).
std::vector<NamedTensor> ValuesOf(const std::vector<Parameter>& params);

/// Growable scratch memory handing out matrix views; it only reallocates when a view is larger
/// than any before, so hot paths are allocation-free after the first call at the largest batch.
class Workspace {
 public:
  /// A rows x cols view; contents are unspecified. Invalidates earlier views only if it grows.
  MatrixMap View(Index rows, Index cols);
  /// A read-only view of memory handed out before; rows * cols must fit.
  ConstMatrixMap View(Index rows, Index cols) const;

 private:
  std::vector<float, Eigen::aligned_allocator<float>> data_;
};

}  // namespace bdrl::nn
