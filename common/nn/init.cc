#include "common/nn/init.h"

#include <Eigen/QR>
#include <cmath>

namespace bdrl::nn {
namespace {

void FillUniform(Matrix& m, float bound, Rng& rng) {
  for (Index r = 0; r < m.rows(); ++r) {
    for (Index c = 0; c < m.cols(); ++c) m(r, c) = Uniform(rng, -bound, bound);
  }
}

}  // namespace

void InitPyTorchDefault(Linear& layer, Rng& rng) {
  const float bound = 1.0f / std::sqrt(static_cast<float>(layer.in_features()));
  FillUniform(layer.weight(), bound, rng);
  FillUniform(layer.bias(), bound, rng);
}

// As torch.nn.init.orthogonal_: QR of a (rows >= cols) Gaussian matrix, Q's columns signed by
// diag(R) so the result is uniformly distributed over orthogonal matrices.
void InitOrthogonal(Linear& layer, float gain, Rng& rng) {
  const Index in = layer.in_features();
  const Index out = layer.out_features();
  const Index rows = std::max(in, out);
  const Index cols = std::min(in, out);
  Eigen::MatrixXd a(rows, cols);
  for (Index r = 0; r < rows; ++r) {
    for (Index c = 0; c < cols; ++c) a(r, c) = StandardNormal(rng);
  }
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
  Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(rows, cols);
  const Eigen::MatrixXd r = qr.matrixQR().topRows(cols).triangularView<Eigen::Upper>();
  for (Index c = 0; c < cols; ++c) {
    if (r(c, c) < 0.0) q.col(c) *= -1.0;
  }
  // q is rows x cols with orthonormal columns; W is (in x out).
  const Eigen::MatrixXd w = in >= out ? q : Eigen::MatrixXd(q.transpose());
  layer.weight() = (gain * w).cast<float>();
  layer.bias().setZero();
}

void InitXavierUniform(Linear& layer, float gain, Rng& rng) {
  const float fan_sum = static_cast<float>(layer.in_features() + layer.out_features());
  FillUniform(layer.weight(), gain * std::sqrt(6.0f / fan_sum), rng);
  layer.bias().setZero();
}

void InitPyTorchDefault(Mlp& mlp, Rng& rng) {
  for (int l = 0; l < mlp.num_layers(); ++l) InitPyTorchDefault(mlp.layer(l), rng);
}

void InitOrthogonal(Mlp& mlp, float hidden_gain, float output_gain, Rng& rng) {
  for (int l = 0; l < mlp.num_layers(); ++l) {
    InitOrthogonal(mlp.layer(l), l + 1 == mlp.num_layers() ? output_gain : hidden_gain, rng);
  }
}

void InitXavierUniform(Mlp& mlp, float gain, Rng& rng) {
  for (int l = 0; l < mlp.num_layers(); ++l) InitXavierUniform(mlp.layer(l), gain, rng);
}

}  // namespace bdrl::nn
