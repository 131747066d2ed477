#pragma once
// When two neighbouring pixels belong to one surface. Used by normal estimation, by the
// line-of-sight ICP (a quad spanning a depth discontinuity is not surface) and by meshing, so all
// three agree on where the surface breaks.
#include <cmath>

#include "core/camera_model.hpp"

namespace sightline::core {

struct ContinuityConfig {
  double noise_margin_m = 0.03;   // range jumps this small are always surface (sensor noise)
  double max_incidence_deg = 80;  // surfaces steeper than this to the line of sight are edges
};

// Largest range difference (m) between neighbouring pixels at range r that is still surface:
// a plane at incidence theta changes range by about r * pixel_angle * tan(theta) per pixel.
class ContinuityTest {
 public:
  ContinuityTest(const CameraModel& camera, const ContinuityConfig& config)
      : margin_m_(config.noise_margin_m),
        slope_per_m_(std::tan(config.max_incidence_deg * M_PI / 180.0) /
                     std::min(camera.fx, camera.fy)) {}

  // `pixels` apart: the slope allowance grows with the distance on the grid.
  bool Continuous(float range_a_m, float range_b_m, int pixels = 1) const {
    const float r = std::max(range_a_m, range_b_m);
    return std::abs(range_a_m - range_b_m) <= margin_m_ + slope_per_m_ * r * pixels;
  }
  float margin_m() const { return margin_m_; }
  float slope_per_m() const { return slope_per_m_; }

 private:
  float margin_m_;
  float slope_per_m_;
};

}  // namespace sightline::core
