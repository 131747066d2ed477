#pragma once
// Sensor noise model (paper §2.2). For intensity sensors (ToF): sigma(I) and bias(I) as cubic
// splines over received intensity, and a valid intensity window. For depth-only sensors: a
// quadratic sigma(z) = a + b (z - z0)^2 (Kinect: 0.0012 + 0.0019 (z - 0.4)^2 m) and no bias.
#include <string>

#include "core/cubic_spline.hpp"

namespace sightline::core {

enum class NoiseKind {
  kIntensity,  // sigma and bias from the received intensity (DP200)
  kDepth,      // sigma from the range alone (sensors without intensity)
};

struct NoiseModel {
  NoiseKind kind = NoiseKind::kDepth;
  CubicSpline sigma_of_intensity;   // m, over intensity (kIntensity)
  CubicSpline bias_of_intensity;    // m, measured minus true range, over intensity (kIntensity)
  double min_intensity = 0;         // below: too dark, no measurement
  double max_intensity = 1e30;      // above: saturated, no measurement
  double depth_sigma_a_m = 0.0012;  // sigma(z) = a + b (z - z0)^2 (kDepth)
  double depth_sigma_b_per_m = 0.0019;
  double depth_sigma_z0_m = 0.4;
  double min_sigma_m = 1e-4;  // floor, so weights 1/sigma stay finite

  // Standard deviation of the range (m) for a pixel with intensity I and range r (m).
  double Sigma(double intensity, double range_m) const;
  // Mean error (m) to subtract from a measured range: zero for depth-only models.
  double Bias(double intensity) const;
  bool IntensityInWindow(double intensity) const {
    return intensity >= min_intensity && intensity <= max_intensity;
  }
  // Empty when usable; otherwise what is wrong, for the boundary that loaded it to report.
  std::string Validate() const;
};

// The Kinect v1 depth noise model (Nguyen et al.): sigma = 0.0012 + 0.0019 (z - 0.4)^2 m.
NoiseModel KinectDepthNoise();

}  // namespace sightline::core
