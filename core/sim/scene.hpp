#pragma once
// A ray-castable scene of simple primitives, each with a diffuse albedo in (0, 1]: finite
// rectangles (two-sided), oriented solid boxes and vertical (world-y) solid cylinders. The world
// frame follows the camera convention: x right, y down, z forward. Kept deliberately flat (one
// vector per primitive kind, precomputed frames) so a 640x480 cast stays cheap without a BVH.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <vector>

namespace sightline::core::sim {

// A ray hit: distance along a unit ray (so t_m is the radial range), the surface normal facing
// the ray origin (n . dir <= 0), and the surface's albedo.
struct Hit {
  double t_m = 0;
  Eigen::Vector3d normal_world = Eigen::Vector3d::Zero();
  double albedo = 0;
};

class Scene {
 public:
  // Rectangle centred at center_world spanning +-half_u_m along axis_u_world and +-half_v_m along
  // axis_v_world (world frame, m). The axes need not be unit; v is orthogonalised against u.
  // Seen from both sides. Precondition: axes non-parallel, half sizes > 0, albedo in (0, 1].
  void AddRectangle(const Eigen::Vector3d& center_world, const Eigen::Vector3d& axis_u_world,
                    const Eigen::Vector3d& axis_v_world, double half_u_m, double half_v_m,
                    double albedo);
  // Solid box with half extents (m) along the axes of the box frame, T_world_box placing its
  // centre and orientation. Seen from outside only: a ray starting inside it does not hit it.
  void AddBox(const Eigen::Isometry3d& T_world_box, const Eigen::Vector3d& half_extents_m,
              double albedo);
  // Axis-aligned solid box between two world corners (m); a shorthand for AddBox.
  void AddAlignedBox(const Eigen::Vector3d& min_world, const Eigen::Vector3d& max_world,
                     double albedo);
  // Solid vertical cylinder (axis parallel to world y) through (center_x_m, *, center_z_m),
  // spanning world y in [y_min_m, y_max_m] (y points down, so y_min_m is its top), with flat caps.
  // Seen from outside only.
  void AddCylinder(double center_x_m, double center_z_m, double radius_m, double y_min_m,
                   double y_max_m, double albedo);

  // Nearest hit with 0 < t <= max_t_m along origin_world + t * unit_dir_world (world frame, m);
  // nullopt when nothing is hit. Precondition: unit_dir_world has unit length.
  std::optional<Hit> Intersect(const Eigen::Vector3d& origin_world,
                               const Eigen::Vector3d& unit_dir_world, double max_t_m) const;

  int PrimitiveCount() const {
    return static_cast<int>(rectangles_.size() + boxes_.size() + cylinders_.size());
  }

 private:
  struct Rectangle {
    Eigen::Vector3d center;
    Eigen::Vector3d u;  // unit
    Eigen::Vector3d v;  // unit, orthogonal to u
    Eigen::Vector3d n;  // u x v
    double half_u;
    double half_v;
    double albedo;
  };
  struct Box {
    Eigen::Matrix3d R_box_world;  // rotation into the box frame
    Eigen::Vector3d center;       // world
    Eigen::Matrix3d R_world_box;  // to rotate the box-frame normal back
    Eigen::Vector3d half;
    double albedo;
  };
  struct Cylinder {
    double cx, cz, radius, y_min, y_max, albedo;
  };

  std::vector<Rectangle> rectangles_;
  std::vector<Box> boxes_;
  std::vector<Cylinder> cylinders_;
};

}  // namespace sightline::core::sim
