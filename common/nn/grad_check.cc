#include "common/nn/grad_check.h"

#include <algorithm>
#include <cmath>

namespace bdrl::nn {

Matrix NumericalGradient(const std::function<double()>& f, MatrixRef x, float step) {
  Matrix grad(x.rows(), x.cols());
  for (Index r = 0; r < x.rows(); ++r) {
    for (Index c = 0; c < x.cols(); ++c) {
      const float saved = x(r, c);
      x(r, c) = saved + step;
      const double plus = f();
      x(r, c) = saved - step;
      const double minus = f();
      x(r, c) = saved;
      // Divide by the step actually taken after float rounding.
      const double h = static_cast<double>(saved + step) - static_cast<double>(saved - step);
      grad(r, c) = static_cast<float>((plus - minus) / h);
    }
  }
  return grad;
}

double MaxScaledError(const ConstMatrixRef& a, const ConstMatrixRef& b, double atol, double rtol) {
  double worst = 0.0;
  for (Index r = 0; r < a.rows(); ++r) {
    for (Index c = 0; c < a.cols(); ++c) {
      const double diff = std::fabs(static_cast<double>(a(r, c)) - b(r, c));
      worst = std::max(worst, diff / (atol + rtol * std::fabs(static_cast<double>(b(r, c)))));
    }
  }
  return worst;
}

Matrix RandomMatrix(Index rows, Index cols, Rng& rng, float scale) {
  Matrix m(rows, cols);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = Uniform(rng, -scale, scale);
  return m;
}

double Contract(const ConstMatrixRef& c, const ConstMatrixRef& y) {
  return (c.cast<double>().array() * y.cast<double>().array()).sum();
}

}  // namespace bdrl::nn
