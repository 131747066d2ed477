#include "core/aligned_normal_baseline.hpp"

#include <algorithm>
#include <cmath>

namespace sightline::core {

double PixelNoisePerPitch(const std::vector<float>& range_m, const CameraModel& camera,
                          int row_stride) {
  const int w = camera.width, h = camera.height;
  if (w < 3 || range_m.size() != static_cast<size_t>(w) * h) return 0;
  const float focal = static_cast<float>(std::min(camera.fx, camera.fy));
  std::vector<float> ratios;
  ratios.reserve(static_cast<size_t>(w) * (h / std::max(row_stride, 1) + 1));
  for (int v = 0; v < h; v += std::max(row_stride, 1)) {
    const float* row = range_m.data() + static_cast<size_t>(v) * w;
    for (int u = 1; u + 1 < w; ++u) {
      const float a = row[u - 1], b = row[u], c = row[u + 1];
      if (!(std::isfinite(a) && std::isfinite(b) && std::isfinite(c)) || !(b > 0)) continue;
      ratios.push_back(std::abs(a - 2 * b + c) * focal / b);
    }
  }
  if (ratios.size() < 64) return 0;
  const auto mid = ratios.begin() + static_cast<ptrdiff_t>(ratios.size() / 2);
  std::nth_element(ratios.begin(), mid, ratios.end());
  // Median absolute value of a normal variable = 0.6745 of its sigma; second differences of
  // independent errors have sigma sqrt(6) times theirs.
  return *mid / (0.6745 * std::sqrt(6.0));
}

int NarrowestNormalRadiusPx(double noise_per_pitch, double max_noise_rad, int widest_px) {
  const int widest = std::max(widest_px, 1);
  if (!(max_noise_rad > 0) || !std::isfinite(noise_per_pitch)) return widest;
  const double radius = std::ceil(0.71 * std::max(noise_per_pitch, 0.0) / max_noise_rad);
  return std::clamp(static_cast<int>(std::min(radius, 1e6)), 1, widest);
}

}  // namespace sightline::core
