#include "core/sim/dp200_noise_model.hpp"

namespace sightline::core::sim {

NoiseModel Dp200NoiseModel() {
  NoiseModel model;
  model.kind = NoiseKind::kIntensity;
  // Knots chosen to follow the paper's curves: gradual fall of sigma from dark to I ~ 350, then a
  // sharp rise into saturation; the knot at 370 keeps the spline from overshooting below ~3.7 mm.
  model.sigma_of_intensity = CubicSpline(
      {10, 25, 50, 100, 150, 200, 250, 300, 350, 370, 400, 450},
      {0.040, 0.028, 0.018, 0.011, 0.008, 0.0065, 0.0054, 0.0046, 0.0040, 0.0065, 0.020, 0.050});
  // Mean error: flat ~1-2 cm in the useful band, sharp below 50 (dark), rising toward saturation.
  model.bias_of_intensity = CubicSpline(
      {10, 20, 35, 50, 100, 150, 200, 250, 300, 350, 400, 450},
      {0.080, 0.050, 0.030, 0.018, 0.012, 0.010, 0.010, 0.012, 0.018, 0.028, 0.040, 0.050});
  model.min_intensity = 15;
  model.max_intensity = 400;
  return model;
}

}  // namespace sightline::core::sim
