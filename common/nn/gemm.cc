#include "common/nn/gemm.h"

#include <Eigen/Core>
#include <stdexcept>
#include <string>

namespace bdrl::nn {
namespace {

thread_local std::uint64_t flop_count = 0;

// Packing buffers for Eigen's GEBP kernel, owned by this thread and grown on demand.
class Blocking : public Eigen::internal::level3_blocking<float, float> {
 public:
  // Blocking sizes for a row-major m x n result: Eigen solves the transposed (n x m) problem.
  void Configure(Index m, Index n, Index k) {
    m_mc = n;
    m_nc = m;
    m_kc = k;
    Eigen::internal::computeProductBlockingSizes<float, float, 1, Index>(m_kc, m_mc, m_nc, 1);
    const Index size_a = (m_kc * m_mc + 15) / 16 * 16;  // keep block B 64-byte aligned
    const Index size_b = m_kc * m_nc;
    if (static_cast<Index>(storage_.size()) < size_a + size_b) {
      storage_.resize(static_cast<std::size_t>(size_a + size_b));
    }
    m_blockA = storage_.data();
    m_blockB = storage_.data() + size_a;
  }

 private:
  std::vector<float, Eigen::aligned_allocator<float>> storage_;
};

Blocking& ThreadBlocking() {
  thread_local Blocking blocking;
  return blocking;
}

// A row-major matrix read transposed is the same memory read column-major.
template <int LhsOrder, int RhsOrder>
void RunKernel(Index m, Index n, Index k, const float* a, Index lda, const float* b, Index ldb,
               float* c, Index ldc, float alpha) {
  using Kernel =
      Eigen::internal::general_matrix_matrix_product<Index, float, LhsOrder, false, float, RhsOrder,
                                                     false, Eigen::RowMajor, 1>;
  Blocking& blocking = ThreadBlocking();
  blocking.Configure(m, n, k);
  Kernel::run(m, n, k, a, lda, b, ldb, c, 1, ldc, alpha, blocking, nullptr);
}

// Small and vector products: Eigen's GEMV and coefficient-based kernels do not allocate.
void EigenProduct(const ConstMatrixRef& a, Op op_a, const ConstMatrixRef& b, Op op_b, MatrixRef& c,
                  float alpha) {
  const bool ta = op_a == Op::kTranspose;
  const bool tb = op_b == Op::kTranspose;
  if (!ta && !tb) {
    c.noalias() += alpha * a * b;
  } else if (ta && !tb) {
    c.noalias() += alpha * a.transpose() * b;
  } else if (!ta && tb) {
    c.noalias() += alpha * a * b.transpose();
  } else {
    c.noalias() += alpha * a.transpose() * b.transpose();
  }
}

}  // namespace

void Gemm(const ConstMatrixRef& a, Op op_a, const ConstMatrixRef& b, Op op_b, MatrixRef c,
          float alpha, float beta) {
  const bool ta = op_a == Op::kTranspose;
  const bool tb = op_b == Op::kTranspose;
  const Index m = ta ? a.cols() : a.rows();
  const Index k = ta ? a.rows() : a.cols();
  const Index kb = tb ? b.cols() : b.rows();
  const Index n = tb ? b.rows() : b.cols();
  if (k != kb || c.rows() != m || c.cols() != n) {
    throw std::invalid_argument("Gemm: shapes " + std::to_string(m) + "x" + std::to_string(k) +
                                " * " + std::to_string(kb) + "x" + std::to_string(n) + " -> " +
                                std::to_string(c.rows()) + "x" + std::to_string(c.cols()));
  }
  if (beta == 0.0f) {
    c.setZero();
  } else if (beta != 1.0f) {
    c *= beta;
  }
  if (m == 0 || n == 0 || k == 0) return;
  flop_count += static_cast<std::uint64_t>(2 * m * n * k);
  if (m == 1 || n == 1 || m + n + k < 20) {
    EigenProduct(a, op_a, b, op_b, c, alpha);
    return;
  }
  const Index lda = a.outerStride();
  const Index ldb = b.outerStride();
  const Index ldc = c.outerStride();
  if (!ta && !tb) {
    RunKernel<Eigen::RowMajor, Eigen::RowMajor>(m, n, k, a.data(), lda, b.data(), ldb, c.data(),
                                                ldc, alpha);
  } else if (ta && !tb) {
    RunKernel<Eigen::ColMajor, Eigen::RowMajor>(m, n, k, a.data(), lda, b.data(), ldb, c.data(),
                                                ldc, alpha);
  } else if (!ta && tb) {
    RunKernel<Eigen::RowMajor, Eigen::ColMajor>(m, n, k, a.data(), lda, b.data(), ldb, c.data(),
                                                ldc, alpha);
  } else {
    RunKernel<Eigen::ColMajor, Eigen::ColMajor>(m, n, k, a.data(), lda, b.data(), ldb, c.data(),
                                                ldc, alpha);
  }
}

std::uint64_t GemmFlopCount() { return flop_count; }

}  // namespace bdrl::nn
