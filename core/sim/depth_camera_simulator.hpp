#pragma once
// A structured-light depth camera of the Kinect v1 class, beside the DP200 (dp200_simulator.hpp):
// no intensity, depth along the optical axis (z), the axial noise of a depth-only NoiseModel
// (Nguyen et al.: sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 m), each depth then rounded to the
// sensor's disparity grid (1/8 px over a 7.5 cm baseline: steps of z^2 / (8 f b), 3 mm at 1 m),
// and nothing outside its working range. Lets the tracker's depth-only branch be measured against
// known truth, as the DP200 simulator does for time-of-flight.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <random>
#include <vector>

#include "core/camera_model.hpp"
#include "core/noise_model.hpp"
#include "core/range_image.hpp"
#include "core/sim/scene.hpp"

namespace sightline::core::sim {

struct DepthCameraConfig {
  CameraModel camera = TumKinectCamera();  // 640x480, f = 525 px, z-depth
  NoiseModel noise = KinectDepthNoise();   // kind kDepth: sigma of z
  double min_depth_m = 0.5;                // closer or farther: no depth (0 in the sensor's PNG)
  double max_depth_m = 4.5;
  double baseline_m = 0.075;         // projector to camera
  double disparity_step_px = 0.125;  // 0 = no rounding
  bool with_noise = true;            // false: exact depth (range window kept, no rounding)
  uint64_t seed = 1;
};

class DepthCameraSimulator {
 public:
  // Precondition: config.camera.IsValid() with RangeKind::kZDepth, config.noise.kind == kDepth.
  explicit DepthCameraSimulator(DepthCameraConfig config);

  // One capture of `scene` from T_world_sensor (sensor frame -> world): depth z (m) where a ray
  // hits within the working range, z + N(0, sigma(z)) rounded to the disparity grid; NaN
  // elsewhere. No intensity; t_capture_ns is 0 for the caller to set. Advances the generator.
  RangeImage Capture(const Scene& scene, const Eigen::Isometry3d& T_world_sensor);

  // The depth the disparity grid holds nearest to z (m): z itself without rounding.
  double OnDisparityGrid(double z_m) const;

  const DepthCameraConfig& config() const { return config_; }

 private:
  DepthCameraConfig config_;
  std::vector<Eigen::Vector3d> unit_rays_sensor_;  // per pixel, row-major, built once
  std::mt19937_64 rng_;
};

}  // namespace sightline::core::sim
