#include "core/range_meshing.hpp"

namespace sightline::core {

TriangleMesh MeshSurface(const SurfaceFrame& frame) {
  TriangleMesh mesh;
  const int w = frame.width(), h = frame.height();
  std::vector<int> vertex_of_pixel(frame.points.size(), -1);
  auto vertex = [&](int k) {
    if (vertex_of_pixel[k] < 0) {
      vertex_of_pixel[k] = static_cast<int>(mesh.vertices.size());
      mesh.vertices.push_back(frame.points[k]);
      const Eigen::Vector3f& n = frame.normals[k];
      // A surface pixel without its own normal (grid border) takes the view direction's reverse.
      mesh.normals.push_back(n.allFinite() ? n : Eigen::Vector3f(-frame.points[k].normalized()));
    }
    return vertex_of_pixel[k];
  };
  for (int j = 0; j + 1 < h; ++j) {
    for (int i = 0; i + 1 < w; ++i) {
      const uint8_t bits = frame.triangles[frame.QuadIndex(i, j)];
      if (!bits) continue;
      const int p00 = j * w + i, p10 = p00 + 1, p01 = p00 + w, p11 = p01 + 1;
      // Vertex order chosen so (b - a) x (c - a) points toward the sensor (x right, y down).
      if (bits & kTriangleA) mesh.triangles.emplace_back(vertex(p00), vertex(p11), vertex(p10));
      if (bits & kTriangleB) mesh.triangles.emplace_back(vertex(p00), vertex(p01), vertex(p11));
    }
  }
  return mesh;
}

TriangleMesh MeshSurfaceInWorld(const SurfaceFrame& frame,
                                const Eigen::Isometry3d& T_world_sensor) {
  TriangleMesh mesh = MeshSurface(frame);
  mesh.Transform(T_world_sensor);
  return mesh;
}

TriangleMesh MeshRangeImageInWorld(const RangeImage& image, const CameraModel& camera,
                                   const NoiseModel& noise, const Eigen::Isometry3d& T_world_sensor,
                                   int max_width_px, const SurfaceConfig& config) {
  RangeImage level = image;
  CameraModel level_camera = camera;
  while (max_width_px > 0 && level_camera.width > max_width_px && level_camera.width >= 4 &&
         level_camera.height >= 4) {
    level = Downsample2x(level, static_cast<float>(config.continuity.noise_margin_m));
    level_camera = level_camera.Halved();
  }
  return MeshSurfaceInWorld(PrepareSurface(level, level_camera, noise, config), T_world_sensor);
}

}  // namespace sightline::core
