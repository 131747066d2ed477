#include "core/noise_model.hpp"

#include <algorithm>
#include <cmath>

namespace sightline::core {

double NoiseModel::Sigma(double intensity, double range_m) const {
  double sigma;
  if (kind == NoiseKind::kIntensity && sigma_of_intensity.IsValid()) {
    // Clamp to the calibrated window: outside it the pixel is invalid anyway.
    const double i =
        std::clamp(intensity, sigma_of_intensity.xs().front(), sigma_of_intensity.xs().back());
    sigma = sigma_of_intensity(i);
  } else {
    const double dz = range_m - depth_sigma_z0_m;
    sigma = depth_sigma_a_m + depth_sigma_b_per_m * dz * dz;
  }
  return std::max(sigma, min_sigma_m);
}

double NoiseModel::Bias(double intensity) const {
  if (kind != NoiseKind::kIntensity || !bias_of_intensity.IsValid()) return 0.0;
  const double i =
      std::clamp(intensity, bias_of_intensity.xs().front(), bias_of_intensity.xs().back());
  return bias_of_intensity(i);
}

std::string NoiseModel::Validate() const {
  // The ranges are wide for any range sensor (sigma and bias within 10 m, a calibration of a few
  // dozen bins), and bound what a session stores and evaluates per pixel.
  constexpr size_t kMaxKnots = 256;
  constexpr double kMaxMetres = 10;
  if (kind == NoiseKind::kIntensity) {
    if (!sigma_of_intensity.IsValid())
      return "intensity noise model needs a sigma(I) spline with >= 2 increasing knots";
    if (sigma_of_intensity.xs().size() > kMaxKnots || bias_of_intensity.xs().size() > kMaxKnots)
      return "sigma(I) and bias(I) take at most 256 knots";
    for (double s : sigma_of_intensity.ys())
      if (!(s > 0 && s <= kMaxMetres)) return "sigma(I) knots must be positive (and at most 10 m)";
    for (double b : bias_of_intensity.ys())
      if (!(std::abs(b) <= kMaxMetres)) return "bias(I) knots must be within [-10, 10] m";
    if (!(std::isfinite(min_intensity) && std::isfinite(max_intensity)))
      return "min_intensity and max_intensity must be finite";
    if (!(min_intensity < max_intensity)) return "min_intensity must be below max_intensity";
  } else if (!(depth_sigma_a_m > 0 && depth_sigma_a_m <= 1) ||
             !(depth_sigma_b_per_m >= 0 && depth_sigma_b_per_m <= 1) ||
             !(std::abs(depth_sigma_z0_m) <= 100)) {
    return "depth noise model needs a > 0 and b >= 0 (a at most 1 m, b at most 1 per m, |z0| at "
           "most "
           "100 m)";
  }
  if (!(min_sigma_m > 0 && min_sigma_m <= 1)) return "min_sigma_m must be within (0, 1] m";
  return {};
}

NoiseModel KinectDepthNoise() { return NoiseModel{}; }

}  // namespace sightline::core
