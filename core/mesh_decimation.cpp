#include "core/mesh_decimation.hpp"

#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace sightline::core {

TriangleMesh CropToBox(const TriangleMesh& mesh, const Eigen::AlignedBox3f& box) {
  TriangleMesh out;
  std::vector<int> remap(mesh.vertices.size(), -1);
  const bool normals = mesh.HasNormals();
  const auto use = [&](int i) {
    if (remap[i] < 0) {
      remap[i] = static_cast<int>(out.vertices.size());
      out.vertices.push_back(mesh.vertices[i]);
      if (normals) out.normals.push_back(mesh.normals[i]);
    }
    return remap[i];
  };
  for (const Eigen::Vector3i& t : mesh.triangles) {
    if (!box.contains(mesh.vertices[t.x()]) || !box.contains(mesh.vertices[t.y()]) ||
        !box.contains(mesh.vertices[t.z()]))
      continue;
    out.triangles.emplace_back(use(t.x()), use(t.y()), use(t.z()));
  }
  return out;
}

TriangleMesh DecimateByClustering(const TriangleMesh& mesh, float cell_m) {
  TriangleMesh out;
  if (!(cell_m > 0)) return mesh;
  const bool normals = mesh.HasNormals();
  std::unordered_map<uint64_t, int> cells;
  std::vector<int> cluster(mesh.vertices.size());
  std::vector<Eigen::Vector3f> sum_position, sum_normal;
  std::vector<int> count;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3f& p = mesh.vertices[i];
    // 21 bits per axis: cells of any size over +-1e6 cells, far beyond a map's extent.
    const auto key_of = [&](float x) {
      return static_cast<uint64_t>(static_cast<int64_t>(std::floor(x / cell_m)) + (1 << 20)) &
             0x1FFFFFu;
    };
    const uint64_t key = key_of(p.x()) | key_of(p.y()) << 21 | key_of(p.z()) << 42;
    auto [it, inserted] = cells.try_emplace(key, static_cast<int>(count.size()));
    if (inserted) {
      sum_position.push_back(Eigen::Vector3f::Zero());
      sum_normal.push_back(Eigen::Vector3f::Zero());
      count.push_back(0);
    }
    const int c = it->second;
    cluster[i] = c;
    sum_position[c] += p;
    if (normals) sum_normal[c] += mesh.normals[i];
    ++count[c];
  }
  for (size_t c = 0; c < count.size(); ++c) {
    out.vertices.push_back(sum_position[c] / static_cast<float>(count[c]));
    if (normals) {
      const float n = sum_normal[c].norm();
      out.normals.push_back(n > 0 ? Eigen::Vector3f(sum_normal[c] / n) : Eigen::Vector3f::UnitZ());
    }
  }
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3i m(cluster[t.x()], cluster[t.y()], cluster[t.z()]);
    if (m.x() == m.y() || m.y() == m.z() || m.x() == m.z()) continue;  // collapsed
    out.triangles.push_back(m);
  }
  return out;
}

float ClusterCellForFactor(const TriangleMesh& mesh, int factor) {
  double sum = 0;
  size_t edges = 0;
  for (const Eigen::Vector3i& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) {
      sum += (mesh.vertices[t[k]] - mesh.vertices[t[(k + 1) % 3]]).norm();
      ++edges;
    }
  if (edges == 0 || factor <= 1) return 0;
  return static_cast<float>(std::sqrt(static_cast<double>(factor)) * sum / edges);
}

}  // namespace sightline::core
