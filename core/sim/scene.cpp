#include "core/sim/scene.hpp"

#include <cassert>
#include <cmath>

namespace sightline::core::sim {
namespace {

// Hits closer than this are treated as the ray's own origin surface (self-intersection guard).
constexpr double kMinT = 1e-9;
// Directions with a component below this are parallel to the slab / plane.
constexpr double kParallelEps = 1e-12;

}  // namespace

void Scene::AddRectangle(const Eigen::Vector3d& center_world, const Eigen::Vector3d& axis_u_world,
                         const Eigen::Vector3d& axis_v_world, double half_u_m, double half_v_m,
                         double albedo) {
  assert(half_u_m > 0 && half_v_m > 0 && albedo > 0 && albedo <= 1);
  const Eigen::Vector3d u = axis_u_world.normalized();
  const Eigen::Vector3d v = (axis_v_world - axis_v_world.dot(u) * u).normalized();
  assert(v.allFinite());
  rectangles_.push_back({center_world, u, v, u.cross(v), half_u_m, half_v_m, albedo});
}

void Scene::AddBox(const Eigen::Isometry3d& T_world_box, const Eigen::Vector3d& half_extents_m,
                   double albedo) {
  assert((half_extents_m.array() > 0).all() && albedo > 0 && albedo <= 1);
  const Eigen::Matrix3d R_world_box = T_world_box.rotation();
  boxes_.push_back(
      {R_world_box.transpose(), T_world_box.translation(), R_world_box, half_extents_m, albedo});
}

void Scene::AddAlignedBox(const Eigen::Vector3d& min_world, const Eigen::Vector3d& max_world,
                          double albedo) {
  Eigen::Isometry3d T_world_box = Eigen::Isometry3d::Identity();
  T_world_box.translation() = 0.5 * (min_world + max_world);
  AddBox(T_world_box, 0.5 * (max_world - min_world), albedo);
}

void Scene::AddCylinder(double center_x_m, double center_z_m, double radius_m, double y_min_m,
                        double y_max_m, double albedo) {
  assert(radius_m > 0 && y_min_m < y_max_m && albedo > 0 && albedo <= 1);
  cylinders_.push_back({center_x_m, center_z_m, radius_m, y_min_m, y_max_m, albedo});
}

std::optional<Hit> Scene::Intersect(const Eigen::Vector3d& origin_world,
                                    const Eigen::Vector3d& unit_dir_world, double max_t_m) const {
  const Eigen::Vector3d& o = origin_world;
  const Eigen::Vector3d& d = unit_dir_world;
  double best_t = max_t_m;
  Eigen::Vector3d best_n = Eigen::Vector3d::Zero();
  double best_albedo = 0;
  bool found = false;

  for (const Rectangle& r : rectangles_) {
    const double denom = r.n.dot(d);
    if (std::abs(denom) < kParallelEps) continue;
    const double t = r.n.dot(r.center - o) / denom;
    if (t <= kMinT || t >= best_t) continue;
    const Eigen::Vector3d p = o + t * d - r.center;
    if (std::abs(p.dot(r.u)) > r.half_u || std::abs(p.dot(r.v)) > r.half_v) continue;
    best_t = t;
    best_n = denom > 0 ? Eigen::Vector3d(-r.n) : r.n;  // two-sided: face the viewer
    best_albedo = r.albedo;
    found = true;
  }

  for (const Box& b : boxes_) {
    // Slab test in the box frame; the entry slab gives the face and so the normal.
    const Eigen::Vector3d ol = b.R_box_world * (o - b.center);
    const Eigen::Vector3d dl = b.R_box_world * d;
    double t_near = -1e300, t_far = 1e300;
    int near_axis = -1;
    bool miss = false;
    for (int i = 0; i < 3 && !miss; ++i) {
      if (std::abs(dl[i]) < kParallelEps) {
        miss = std::abs(ol[i]) > b.half[i];
        continue;
      }
      const double inv = 1.0 / dl[i];
      double t0 = (-b.half[i] - ol[i]) * inv;
      double t1 = (b.half[i] - ol[i]) * inv;
      if (t0 > t1) std::swap(t0, t1);
      if (t0 > t_near) {
        t_near = t0;
        near_axis = i;
      }
      t_far = std::min(t_far, t1);
      miss = t_near > t_far;
    }
    // t_near <= kMinT: the origin is inside (or on) the solid, which is seen from outside only.
    if (miss || near_axis < 0 || t_near <= kMinT || t_near >= best_t) continue;
    Eigen::Vector3d n_box = Eigen::Vector3d::Zero();
    n_box[near_axis] = dl[near_axis] > 0 ? -1.0 : 1.0;
    best_t = t_near;
    best_n = b.R_world_box * n_box;
    best_albedo = b.albedo;
    found = true;
  }

  for (const Cylinder& c : cylinders_) {
    const double ox = o.x() - c.cx, oz = o.z() - c.cz;
    const double a = d.x() * d.x() + d.z() * d.z();
    const double half_b = ox * d.x() + oz * d.z();
    const double cc = ox * ox + oz * oz - c.radius * c.radius;
    // Side entry: only when starting outside the infinite cylinder (cc > 0).
    if (a > kParallelEps && cc > 0) {
      const double disc = half_b * half_b - a * cc;
      if (disc < 0) continue;  // misses the infinite cylinder, so the caps too
      const double t = (-half_b - std::sqrt(disc)) / a;
      const double y = o.y() + t * d.y();
      if (t > kMinT && t < best_t && y >= c.y_min && y <= c.y_max) {
        best_t = t;
        best_n = Eigen::Vector3d((ox + t * d.x()) / c.radius, 0, (oz + t * d.z()) / c.radius);
        best_albedo = c.albedo;
        found = true;
        continue;  // a side entry is the first contact with the solid
      }
    }
    // Cap entry: from above the top (y < y_min) moving +y, or below the bottom moving -y.
    double cap_y;
    double cap_ny;
    if (o.y() < c.y_min && d.y() > kParallelEps) {
      cap_y = c.y_min;
      cap_ny = -1;
    } else if (o.y() > c.y_max && d.y() < -kParallelEps) {
      cap_y = c.y_max;
      cap_ny = 1;
    } else {
      continue;
    }
    const double t = (cap_y - o.y()) / d.y();
    if (t <= kMinT || t >= best_t) continue;
    const double px = ox + t * d.x(), pz = oz + t * d.z();
    if (px * px + pz * pz > c.radius * c.radius) continue;
    best_t = t;
    best_n = Eigen::Vector3d(0, cap_ny, 0);
    best_albedo = c.albedo;
    found = true;
  }

  if (!found) return std::nullopt;
  return Hit{best_t, best_n, best_albedo};
}

}  // namespace sightline::core::sim
