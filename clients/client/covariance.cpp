#include "clients/client/covariance.hpp"

#include <Eigen/Eigenvalues>

namespace sightline::client {
namespace {

// Below this ratio to the largest eigenvalue a direction counts as unconstrained: its variance
// would be more than 1e12 times the best-constrained one, which is noise, not a measurement.
constexpr double kMinEigenRatio = 1e-12;

}  // namespace

std::optional<core::Matrix6d> CovarianceFromInformation(const core::Matrix6d& information) {
  if (!information.allFinite()) return std::nullopt;
  const core::Matrix6d symmetric = 0.5 * (information + information.transpose());
  const Eigen::SelfAdjointEigenSolver<core::Matrix6d> solver(symmetric);
  if (solver.info() != Eigen::Success) return std::nullopt;
  const core::Vector6d& eigenvalues = solver.eigenvalues();  // ascending
  const double largest = eigenvalues(5);
  if (!(largest > 0) || !(eigenvalues(0) > kMinEigenRatio * largest)) return std::nullopt;
  const core::Matrix6d& V = solver.eigenvectors();
  return V * eigenvalues.cwiseInverse().asDiagonal() * V.transpose();
}

std::optional<core::Matrix6d> CovarianceFromInformation(
    const google::protobuf::RepeatedField<double>& information) {
  if (information.size() != 36) return std::nullopt;
  core::Matrix6d m;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) m(r, c) = information.Get(6 * r + c);
  return CovarianceFromInformation(m);
}

}  // namespace sightline::client
