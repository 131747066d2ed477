#pragma once
// Degeneracy of a registration: how well the 6x6 system pins each direction of the pose down.
// Rotations are made comparable with translations by scaling them with the scene's
// characteristic distance L (a rotation w moves points by about |w| L).
#include "core/se3.hpp"

namespace sightline::core {

struct Degeneracy {
  Vector6d eigenvalues = Vector6d::Zero();       // of the scaled system, ascending
  Matrix6d eigenvectors = Matrix6d::Identity();  // columns, in scaled [v; w L] coordinates
  double min_eigen_ratio = 0;     // lambda_min / lambda_max: 1 = isotropic, 0 = unconstrained
  double condition = 0;           // lambda_max / lambda_min (infinity when lambda_min = 0)
  int degenerate_directions = 0;  // eigenvalues below ratio_threshold * lambda_max
  bool degenerate = false;
  double length_scale_m = 1;  // L used for the scaling
};

// Eigen-analysis of a normal-equations matrix H (in [v; w] coordinates).
Degeneracy AnalyzeDegeneracy(const Matrix6d& H, double length_scale_m, double ratio_threshold);

// Solves H x = -g within the directions `degeneracy` found constrained, leaving x at zero along
// the unconstrained ones (solution remapping): those keep their prior (initial) value.
Vector6d SolveConstrained(const Matrix6d& H, const Vector6d& g, const Degeneracy& degeneracy);

// The part of the update x (in [v; w] coordinates) that lies in the directions `degeneracy`
// found constrained; along the unconstrained ones it is zero.
Vector6d ProjectConstrained(const Vector6d& x, const Degeneracy& degeneracy);

}  // namespace sightline::core
