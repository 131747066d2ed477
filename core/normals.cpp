#include "core/normals.hpp"

#include <algorithm>
#include <optional>

namespace sightline::core {

namespace {
// Tangent along one image axis at pixel k, neighbours k - step and k + step, `pixels` away.
std::optional<Eigen::Vector3f> Tangent(const VertexMap& vertices, const std::vector<float>& range_m,
                                       const ContinuityTest& continuous, int k, int step,
                                       int pixels, bool has_prev, bool has_next) {
  const float r = range_m[k];
  const bool prev = has_prev && continuous.Continuous(r, range_m[k - step], pixels);
  const bool next = has_next && continuous.Continuous(r, range_m[k + step], pixels);
  const auto& p = vertices.points;
  if (prev && next) return p[k + step] - p[k - step];
  if (next) return p[k + step] - p[k];
  if (prev) return p[k] - p[k - step];
  return std::nullopt;
}
}  // namespace

std::vector<Eigen::Vector3f> EstimateNormals(const VertexMap& vertices,
                                             const std::vector<float>& range_m,
                                             const ContinuityTest& continuous, int radius_px) {
  radius_px = std::max(radius_px, 1);
  const int w = vertices.width, h = vertices.height;
  const float nan = kInvalidRange;
  std::vector<Eigen::Vector3f> normals(vertices.points.size(), Eigen::Vector3f(nan, nan, nan));
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const int k = v * w + u;
      if (!std::isfinite(range_m[k])) continue;
      // Widest baseline first, narrower ones where the wide neighbours are missing or an edge.
      std::optional<Eigen::Vector3f> du, dv;
      for (int r = radius_px; r >= 1 && !du; --r)
        du = Tangent(vertices, range_m, continuous, k, r, r, u >= r, u + r < w);
      if (!du) continue;
      for (int r = radius_px; r >= 1 && !dv; --r)
        dv = Tangent(vertices, range_m, continuous, k, r * w, r, v >= r, v + r < h);
      if (!dv) continue;
      Eigen::Vector3f n = du->cross(*dv);
      const float norm = n.norm();
      if (!(norm > 0)) continue;
      n /= norm;
      if (n.dot(vertices.points[k]) > 0) n = -n;  // face the sensor at the origin
      normals[k] = n;
    }
  }
  return normals;
}

}  // namespace sightline::core
