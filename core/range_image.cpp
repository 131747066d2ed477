#include "core/range_image.hpp"

#include <algorithm>

namespace sightline::core {

int RangeImage::ValidCount() const {
  return static_cast<int>(
      std::count_if(range_m.begin(), range_m.end(), [](float r) { return std::isfinite(r); }));
}

VertexMap ComputeVertexMap(const RangeImage& image, const CameraModel& camera) {
  VertexMap map;
  map.width = image.width;
  map.height = image.height;
  map.points.resize(image.range_m.size());
  // Per column and per row ray components, so the pixel loop is branch-free arithmetic that
  // vectorises: an invalid (NaN) range gives a NaN point by itself; r <= 0 is made NaN too.
  std::vector<float> ray_x(image.width), ray_y(image.height);
  for (int u = 0; u < image.width; ++u) ray_x[u] = static_cast<float>((u - camera.cx) / camera.fx);
  for (int v = 0; v < image.height; ++v) ray_y[v] = static_cast<float>((v - camera.cy) / camera.fy);
  const bool radial = camera.range_kind == RangeKind::kRadial;
  const float nan = kInvalidRange;
  for (int v = 0; v < image.height; ++v) {
    const float* range = image.range_m.data() + static_cast<size_t>(v) * image.width;
    Eigen::Vector3f* out = map.points.data() + static_cast<size_t>(v) * image.width;
    const float y = ray_y[v];
    for (int u = 0; u < image.width; ++u) {
      const float x = ray_x[u];
      const float r = range[u] > 0 ? range[u] : nan;
      // Radial range is along the unit ray; z-depth scales the ray with z = 1.
      const float scale = radial ? r / std::sqrt(x * x + y * y + 1.0f) : r;
      out[u] = Eigen::Vector3f(x * scale, y * scale, scale);
    }
  }
  return map;
}

RangeImage Downsample2x(const RangeImage& image, float max_jump_m) {
  RangeImage out(image.width / 2, image.height / 2, image.HasIntensity());
  out.t_capture_ns = image.t_capture_ns;
  for (int v = 0; v < out.height; ++v) {
    for (int u = 0; u < out.width; ++u) {
      float rs[4], is[4];
      int n = 0;
      float nearest = 1e30f;
      for (int dv = 0; dv < 2; ++dv)
        for (int du = 0; du < 2; ++du) {
          const int idx = image.Index(2 * u + du, 2 * v + dv);
          const float r = image.range_m[idx];
          if (!std::isfinite(r)) continue;
          rs[n] = r;
          is[n] = image.HasIntensity() ? image.intensity[idx] : 0.0f;
          nearest = std::min(nearest, r);
          ++n;
        }
      // Need at least 3 of 4 agreeing pixels: a half-empty block is an edge, not a surface.
      float sum_r = 0, sum_i = 0;
      int kept = 0;
      for (int k = 0; k < n; ++k)
        if (rs[k] - nearest <= max_jump_m) {
          sum_r += rs[k];
          sum_i += is[k];
          ++kept;
        }
      if (kept < 3) continue;
      const int o = out.Index(u, v);
      out.range_m[o] = sum_r / kept;
      if (out.HasIntensity()) out.intensity[o] = sum_i / kept;
    }
  }
  return out;
}

}  // namespace sightline::core
