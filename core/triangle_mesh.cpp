#include "core/triangle_mesh.hpp"

namespace sightline::core {

void TriangleMesh::Transform(const Eigen::Isometry3d& T_new_old) {
  const Eigen::Isometry3f T = T_new_old.cast<float>();
  const Eigen::Matrix3f R = T.linear();
  for (auto& p : vertices) p = T * p;
  for (auto& n : normals) n = R * n;
}

void TriangleMesh::Append(const TriangleMesh& other) {
  const int offset = static_cast<int>(vertices.size());
  const bool keep_normals = (HasNormals() || vertices.empty()) && other.HasNormals();
  if (!keep_normals) normals.clear();
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  if (keep_normals) normals.insert(normals.end(), other.normals.begin(), other.normals.end());
  triangles.reserve(triangles.size() + other.triangles.size());
  for (const auto& t : other.triangles) triangles.push_back(t.array() + offset);
}

}  // namespace sightline::core
