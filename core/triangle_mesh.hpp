#pragma once
// An indexed triangle mesh with per-vertex normals, the map representation of Sightline.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

namespace sightline::core {

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;   // m
  std::vector<Eigen::Vector3f> normals;    // unit, one per vertex (may be empty)
  std::vector<Eigen::Vector3i> triangles;  // vertex indices, counter-clockwise seen from outside

  bool HasNormals() const { return !normals.empty() && normals.size() == vertices.size(); }
  // Maps every vertex and normal through T_new_old.
  void Transform(const Eigen::Isometry3d& T_new_old);
  // Appends `other`, re-indexing its triangles.
  void Append(const TriangleMesh& other);
};

}  // namespace sightline::core
