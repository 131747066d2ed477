#include "core/degeneracy.hpp"

#include <Eigen/Eigenvalues>
#include <limits>

namespace sightline::core {

namespace {
Vector6d Scaling(double length_scale_m) {
  Vector6d s;
  s << 1, 1, 1, 1 / length_scale_m, 1 / length_scale_m, 1 / length_scale_m;
  return s;
}
}  // namespace

Degeneracy AnalyzeDegeneracy(const Matrix6d& H, double length_scale_m, double ratio_threshold) {
  Degeneracy d;
  d.length_scale_m = length_scale_m > 0 ? length_scale_m : 1.0;
  const Vector6d s = Scaling(d.length_scale_m);
  const Matrix6d H_scaled = s.asDiagonal() * H * s.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Matrix6d> solver(H_scaled);
  d.eigenvalues = solver.eigenvalues().cwiseMax(0.0);
  d.eigenvectors = solver.eigenvectors();
  const double lmax = d.eigenvalues(5);
  if (!(lmax > 0)) {
    d.degenerate_directions = 6;
    d.degenerate = true;
    d.condition = std::numeric_limits<double>::infinity();
    return d;
  }
  d.min_eigen_ratio = d.eigenvalues(0) / lmax;
  d.condition =
      d.eigenvalues(0) > 0 ? lmax / d.eigenvalues(0) : std::numeric_limits<double>::infinity();
  for (int k = 0; k < 6; ++k)
    if (d.eigenvalues(k) < ratio_threshold * lmax) ++d.degenerate_directions;
  d.degenerate = d.degenerate_directions > 0;
  return d;
}

Vector6d SolveConstrained(const Matrix6d& H, const Vector6d& g, const Degeneracy& degeneracy) {
  // Solve in the span C of the constrained eigenvectors (scaled coordinates z = S^-1 x):
  // (C^T S H S C) a = -C^T S g, x = S C a. Unconstrained directions get no update.
  const int free_directions = degeneracy.degenerate_directions;
  if (free_directions >= 6) return Vector6d::Zero();
  const Vector6d s = Scaling(degeneracy.length_scale_m);
  const Eigen::Matrix<double, 6, Eigen::Dynamic> C =
      degeneracy.eigenvectors.rightCols(6 - free_directions);
  const Eigen::MatrixXd H_c = C.transpose() * s.asDiagonal() * H * s.asDiagonal() * C;
  const Eigen::VectorXd g_c = C.transpose() * (s.asDiagonal() * g);
  const Eigen::VectorXd a = H_c.ldlt().solve(-g_c);
  return s.asDiagonal() * (C * a);
}

Vector6d ProjectConstrained(const Vector6d& x, const Degeneracy& degeneracy) {
  const int free_directions = degeneracy.degenerate_directions;
  if (free_directions >= 6) return Vector6d::Zero();
  const Vector6d s = Scaling(degeneracy.length_scale_m);
  const Eigen::Matrix<double, 6, Eigen::Dynamic> C =
      degeneracy.eigenvectors.rightCols(6 - free_directions);
  // z = S^-1 x in the scaled coordinates the eigenvectors live in.
  const Vector6d z = x.cwiseQuotient(s);
  return s.asDiagonal() * (C * (C.transpose() * z));
}

}  // namespace sightline::core
