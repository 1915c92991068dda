#pragma once

// Central finite differences for checking hand-written backward passes in tests.

#include <functional>

#include "common/nn/rng.h"
#include "common/nn/tensor.h"

namespace bdrl::nn {

/// d f / d x by central differences (f(x + h) - f(x - h)) / 2h, entry by entry. x is perturbed
/// in place and restored; f should accumulate in double so float32 rounding stays below h^2.
Matrix NumericalGradient(const std::function<double()>& f, MatrixRef x, float step);

/// Largest |a - b| / (atol + rtol |b|) over all entries; <= 1 means "close".
double MaxScaledError(const ConstMatrixRef& a, const ConstMatrixRef& b, double atol, double rtol);

/// A rows x cols test input with entries uniform in [-scale, scale).
Matrix RandomMatrix(Index rows, Index cols, Rng& rng, float scale = 1.0f);

/// sum_ij c_ij y_ij in double: a linear test loss whose gradient wrt y is c.
double Contract(const ConstMatrixRef& c, const ConstMatrixRef& y);

}  // namespace bdrl::nn
