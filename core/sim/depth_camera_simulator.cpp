#include "core/sim/depth_camera_simulator.hpp"

#include <cassert>
#include <cmath>
#include <utility>

namespace sightline::core::sim {

DepthCameraSimulator::DepthCameraSimulator(DepthCameraConfig config)
    : config_(std::move(config)), unit_rays_sensor_(UnitRays(config_.camera)), rng_(config_.seed) {
  assert(config_.camera.IsValid() && config_.camera.range_kind == RangeKind::kZDepth);
  assert(config_.noise.kind == NoiseKind::kDepth && config_.noise.Validate().empty());
}

double DepthCameraSimulator::OnDisparityGrid(double z_m) const {
  if (!(config_.disparity_step_px > 0) || !(z_m > 0)) return z_m;
  // Disparity d = f b / z px, measured in steps of disparity_step_px.
  const double fb = config_.camera.fx * config_.baseline_m;
  const double steps = std::round(fb / z_m / config_.disparity_step_px);
  return steps > 0 ? fb / (steps * config_.disparity_step_px) : z_m;
}

RangeImage DepthCameraSimulator::Capture(const Scene& scene,
                                         const Eigen::Isometry3d& T_world_sensor) {
  const CameraModel& camera = config_.camera;
  RangeImage image(camera.width, camera.height, /*with_intensity=*/false);
  std::normal_distribution<double> standard_normal(0.0, 1.0);
  for (int i = 0; i < camera.PixelCount(); ++i) {
    const Eigen::Vector3d& ray_sensor = unit_rays_sensor_[i];
    // Nothing beyond the working range is seen, so no ray is cast farther.
    const std::optional<Hit> hit =
        scene.Intersect(T_world_sensor.translation(), T_world_sensor.linear() * ray_sensor,
                        config_.max_depth_m / ray_sensor.z());
    if (!hit) continue;
    const double z_true = hit->t_m * ray_sensor.z();
    if (z_true < config_.min_depth_m || z_true > config_.max_depth_m) continue;
    double z = z_true;
    if (config_.with_noise)
      z = OnDisparityGrid(z + config_.noise.Sigma(0, z) * standard_normal(rng_));
    image.range_m[i] = static_cast<float>(z);
  }
  return image;
}

}  // namespace sightline::core::sim
