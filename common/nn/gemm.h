#pragma once

// C = alpha * op(A) * op(B) + beta * C on float32 row-major views.
//
// Large products call Eigen's blocked GEMM kernel directly with packing buffers kept in a
// thread-local workspace. Eigen's own operator* allocates and frees those buffers on every call;
// glibc then trims or unmaps them, and the page faults cost 4x at 256x256x256 (measured 30 vs
// 130 GFLOP/s on one core). Here the buffers are allocated once per thread.
// Small or vector-shaped products fall back to Eigen's allocation-free GEMV / lazy kernels.

#include <cstdint>

#include "common/nn/tensor.h"

namespace bdrl::nn {

enum class Op { kNone, kTranspose };

/// c = alpha * op(a) * op(b) + beta * c. beta == 0 ignores c's old contents (NaN included).
/// @throws std::invalid_argument on mismatched shapes.
void Gemm(const ConstMatrixRef& a, Op op_a, const ConstMatrixRef& b, Op op_b, MatrixRef c,
          float alpha = 1.0f, float beta = 0.0f);

/// Floating-point operations (2 m n k per product) done by Gemm on this thread so far.
std::uint64_t GemmFlopCount();

}  // namespace bdrl::nn
