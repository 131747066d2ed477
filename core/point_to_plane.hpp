#pragma once
// The paper's error term, eq. (1): e = n . (y - x), with x a model vertex and n its normal, both
// carried into the scene frame by T_scene_model, and y the corresponding scene point.
//
// Under the left update T <- Exp([v; w]) T, x moves to x + v + w x x and n to n + w x n, so
//   de/dv = -n,   de/dw = n x (y - x) - x x n = n x y       (exact first order, y held fixed).
#include "core/se3.hpp"

namespace sightline::core {

template <typename Scalar>
struct PointToPlaneTerm {
  Scalar residual_m = 0;
  Eigen::Matrix<Scalar, 6, 1> jacobian = Eigen::Matrix<Scalar, 6, 1>::Zero();  // d e / d [v; w]
};

// x_scene, n_scene: model vertex and unit normal already in the scene frame; y_scene: its match.
// Float in the ICP's inner loop, double in the derivative checks.
template <typename Scalar>
inline PointToPlaneTerm<Scalar> LinearizePointToPlane(const Eigen::Matrix<Scalar, 3, 1>& x_scene,
                                                      const Eigen::Matrix<Scalar, 3, 1>& n_scene,
                                                      const Eigen::Matrix<Scalar, 3, 1>& y_scene) {
  PointToPlaneTerm<Scalar> term;
  term.residual_m = n_scene.dot(y_scene - x_scene);
  const Eigen::Matrix<Scalar, 3, 1> n_cross_y = n_scene.cross(y_scene);
  // Element by element: GCC 12 warns (array-bounds) on the comma initialiser of two 3-vectors.
  for (int k = 0; k < 3; ++k) {
    term.jacobian(k) = -n_scene(k);
    term.jacobian(3 + k) = n_cross_y(k);
  }
  return term;
}

// The residual itself for a model vertex/normal given in the model frame (for derivative checks).
inline double PointToPlaneResidual(const Eigen::Isometry3d& T_scene_model,
                                   const Eigen::Vector3d& x_model, const Eigen::Vector3d& n_model,
                                   const Eigen::Vector3d& y_scene) {
  return (T_scene_model.linear() * n_model).dot(y_scene - T_scene_model * x_model);
}

}  // namespace sightline::core
