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
  d.condition = d.eigenvalues(0) > 0 ? lmax / d.eigenvalues(0)
                                     : std::numeric_limits<double>::infinity();
  for (int k = 0; k < 6; ++k)
    if (d.eigenvalues(k) < ratio_threshold * lmax) ++d.degenerate_directions;
  d.degenerate = d.degenerate_directions > 0;
  return d;
}

Vector6d SolveConstrained(const Matrix6d& H, const Vector6d& g, const Degeneracy& degeneracy) {
  // In scaled coordinates z = S^-1 x: (S H S) z = -S g. Invert only the constrained eigenvalues.
  const Vector6d s = Scaling(degeneracy.length_scale_m);
  const Matrix6d H_scaled = s.asDiagonal() * H * s.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Matrix6d> solver(H_scaled);
  const Vector6d rhs = solver.eigenvectors().transpose() * (-(s.asDiagonal() * g));
  const double lmax = solver.eigenvalues()(5);
  Vector6d z_eigen = Vector6d::Zero();
  const int skip = degeneracy.degenerate_directions;
  for (int k = skip; k < 6; ++k)
    if (solver.eigenvalues()(k) > 1e-12 * lmax) z_eigen(k) = rhs(k) / solver.eigenvalues()(k);
  return s.asDiagonal() * (solver.eigenvectors() * z_eigen);
}

}  // namespace sightline::core
