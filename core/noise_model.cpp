#include "core/noise_model.hpp"

#include <algorithm>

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
  if (kind == NoiseKind::kIntensity) {
    if (!sigma_of_intensity.IsValid())
      return "intensity noise model needs a sigma(I) spline with >= 2 increasing knots";
    for (double s : sigma_of_intensity.ys())
      if (!(s > 0)) return "sigma(I) knots must be positive";
    if (!(min_intensity < max_intensity)) return "min_intensity must be below max_intensity";
  } else if (!(depth_sigma_a_m > 0) || depth_sigma_b_per_m < 0) {
    return "depth noise model needs a > 0 and b >= 0";
  }
  if (!(min_sigma_m > 0)) return "min_sigma_m must be positive";
  return {};
}

NoiseModel KinectDepthNoise() { return NoiseModel{}; }

}  // namespace sightline::core
