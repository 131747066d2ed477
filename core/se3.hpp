#pragma once
// Pose conventions for all of Sightline, fixed in one place.
//  - A pose is an Eigen::Isometry3d named by its frames: T_a_b maps points in frame b to frame a,
//    so T_a_b * T_b_c = T_a_c.
//  - A twist is a 6-vector ordered [v; w]: translation first, then rotation (axis-angle, rad).
//  - Updates are applied on the left: T <- Exp(delta) * T. Jacobians in the core follow this.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace sightline::core {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Skew-symmetric matrix [w]x with [w]x * p = w x p.
inline Eigen::Matrix3d Hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d m;
  m << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return m;
}

// Rotation exponential (Rodrigues). Exact for any angle; series near zero.
Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& w);
// Rotation logarithm: axis-angle vector with angle in [0, pi].
Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R);
// SE(3) exponential of a twist [v; w] (v is the translational part of the tangent, not of T).
Eigen::Isometry3d ExpSE3(const Vector6d& xi);
// SE(3) logarithm, inverse of ExpSE3.
Vector6d LogSE3(const Eigen::Isometry3d& T);

// The nearest proper pose: rotation re-orthonormalised (through a unit quaternion). Apply after
// composing poses, whose rounding errors otherwise compound.
Eigen::Isometry3d Orthonormalized(const Eigen::Isometry3d& T);

// Geodesic rotation angle of R in radians, in [0, pi].
double RotationAngle(const Eigen::Matrix3d& R);

// Builds a pose from a translation (m) and a rotation vector (rad), rotation applied first.
Eigen::Isometry3d MakePose(const Eigen::Vector3d& t, const Eigen::Vector3d& rotation_vector);

// Eq. (7) of the paper: sensor position p_i = R_i p_1 + t_i, with T_world_sensor = [R_i | t_i].
inline Eigen::Vector3d SensorPosition(const Eigen::Isometry3d& T_world_sensor,
                                      const Eigen::Vector3d& p_1 = Eigen::Vector3d::Zero()) {
  return T_world_sensor * p_1;
}
// Eq. (8): view direction v_i = R_i v_1; the sensor looks along +z of its own frame.
inline Eigen::Vector3d ViewDirection(const Eigen::Isometry3d& T_world_sensor,
                                     const Eigen::Vector3d& v_1 = Eigen::Vector3d::UnitZ()) {
  return T_world_sensor.linear() * v_1;
}

}  // namespace sightline::core
