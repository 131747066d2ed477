#pragma once
// The paper's error term, eq. (1): e = n . (y - x), with x a model vertex and n its normal, both
// carried into the scene frame by T_scene_model, and y the corresponding scene point.
//
// Under the left update T <- Exp([v; w]) T, x moves to x + v + w x x and n to n + w x n, so
//   de/dv = -n,   de/dw = n x (y - x) - x x n = n x y       (exact first order, y held fixed).
#include "core/se3.hpp"

namespace sightline::core {

struct PointToPlaneTerm {
  double residual_m = 0;
  Vector6d jacobian = Vector6d::Zero();  // d residual / d [v; w]
};

// x_scene, n_scene: model vertex and unit normal already in the scene frame; y_scene: its match.
inline PointToPlaneTerm LinearizePointToPlane(const Eigen::Vector3d& x_scene,
                                              const Eigen::Vector3d& n_scene,
                                              const Eigen::Vector3d& y_scene) {
  PointToPlaneTerm term;
  term.residual_m = n_scene.dot(y_scene - x_scene);
  term.jacobian.head<3>() = -n_scene;
  term.jacobian.tail<3>() = n_scene.cross(y_scene);
  return term;
}

// The residual itself for a model vertex/normal given in the model frame (for derivative checks).
inline double PointToPlaneResidual(const Eigen::Isometry3d& T_scene_model,
                                   const Eigen::Vector3d& x_model, const Eigen::Vector3d& n_model,
                                   const Eigen::Vector3d& y_scene) {
  return (T_scene_model.linear() * n_model).dot(y_scene - T_scene_model * x_model);
}

}  // namespace sightline::core
