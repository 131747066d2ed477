#include "core/surface_frame.hpp"

#include <algorithm>

#include "core/normals.hpp"

namespace sightline::core {

int SurfaceFrame::ValidNormalCount() const {
  return static_cast<int>(std::count_if(normals.begin(), normals.end(),
                                        [](const Eigen::Vector3f& n) { return n.allFinite(); }));
}

SurfaceFrame PrepareSurface(const RangeImage& image, const CameraModel& camera,
                            const NoiseModel& noise, const SurfaceConfig& config) {
  SurfaceFrame frame;
  frame.camera = camera;
  frame.range_m = image.range_m;
  const VertexMap vertices = ComputeVertexMap(image, camera);
  frame.points = vertices.points;
  const ContinuityTest continuous(camera, config.continuity);
  frame.normals = EstimateNormals(vertices, frame.range_m, continuous, config.normal_radius_px);

  const int w = camera.width, h = camera.height;
  frame.sigma_m.assign(frame.range_m.size(), kInvalidRange);
  for (size_t k = 0; k < frame.range_m.size(); ++k) {
    const float r = frame.range_m[k];
    if (!std::isfinite(r)) continue;
    const double intensity = image.HasIntensity() ? image.intensity[k] : 0.0;
    frame.sigma_m[k] = static_cast<float>(noise.Sigma(intensity, r));
  }

  const size_t quads = static_cast<size_t>(std::max(w - 1, 0)) * std::max(h - 1, 0);
  frame.triangles.assign(quads, 0);
  frame.triangle_planes.assign(2 * quads, Eigen::Vector4f::Zero());
  const auto& p = frame.points;
  auto plane = [&](int a, int b, int c) -> Eigen::Vector4f {
    Eigen::Vector3f n = (p[b] - p[a]).cross(p[c] - p[a]);
    const float norm = n.norm();
    if (!(norm > 0)) return Eigen::Vector4f::Zero();
    n /= norm;
    if (n.dot(p[a]) > 0) n = -n;
    return {n.x(), n.y(), n.z(), n.dot(p[a])};
  };
  const auto& range = frame.range_m;
  auto ok = [&](int a, int b) { return continuous.Continuous(range[a], range[b]); };
  for (int j = 0; j + 1 < h; ++j) {
    for (int i = 0; i + 1 < w; ++i) {
      const int p00 = j * w + i, p10 = p00 + 1, p01 = p00 + w, p11 = p01 + 1;
      // NaN compares false, so Continuous() is false for any invalid pixel.
      const bool diag = ok(p00, p11);
      uint8_t bits = 0;
      const int q = frame.QuadIndex(i, j);
      if (diag && ok(p00, p10) && ok(p10, p11)) {
        frame.triangle_planes[2 * q] = plane(p00, p10, p11);
        if (frame.triangle_planes[2 * q].head<3>().squaredNorm() > 0) bits |= kTriangleA;
      }
      if (diag && ok(p00, p01) && ok(p01, p11)) {
        frame.triangle_planes[2 * q + 1] = plane(p00, p11, p01);
        if (frame.triangle_planes[2 * q + 1].head<3>().squaredNorm() > 0) bits |= kTriangleB;
      }
      frame.triangles[q] = bits;
    }
  }
  return frame;
}

}  // namespace sightline::core
