#include "core/sim/dp200_simulator.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <utility>

namespace sightline::core::sim {
namespace {

// What one pixel's ray sees before any sensor effect.
struct PixelReturn {
  bool hit = false;
  double range_m = 0;    // radial, along the unit ray
  double intensity = 0;  // unclamped received intensity
};

PixelReturn CastPixel(const Scene& scene, const Dp200Config& sensor,
                      const Eigen::Isometry3d& T_world_sensor, const Eigen::Vector3d& ray_sensor) {
  const Eigen::Vector3d dir_world = T_world_sensor.linear() * ray_sensor;
  const std::optional<Hit> hit =
      scene.Intersect(T_world_sensor.translation(), dir_world, kMaxRayLengthM);
  if (!hit) return {};
  // The hit normal faces the ray, so -n.d is the incidence cosine; clamp away rounding.
  const double cos_incidence = std::clamp(-hit->normal_world.dot(dir_world), 0.0, 1.0);
  return {true, hit->t_m, ReceivedIntensity(sensor, hit->albedo, cos_incidence, hit->t_m)};
}

// Radial range along a unit sensor ray expressed in the camera's range kind.
double ToRangeKind(const CameraModel& camera, double radial_m, const Eigen::Vector3d& ray_sensor) {
  return camera.range_kind == RangeKind::kZDepth ? radial_m * ray_sensor.z() : radial_m;
}

}  // namespace

double ReceivedIntensity(const Dp200Config& sensor, double albedo, double cos_incidence,
                         double range_m) {
  return sensor.intensity_gain * albedo * cos_incidence * sensor.exposure / (range_m * range_m);
}

Dp200Simulator::Dp200Simulator(Dp200Config config)
    : config_(std::move(config)), unit_rays_sensor_(UnitRays(config_.camera)), rng_(config_.seed) {
  assert(config_.camera.IsValid() && config_.noise.Validate().empty());
}

RangeImage Dp200Simulator::Capture(const Scene& scene, const Eigen::Isometry3d& T_world_sensor) {
  const CameraModel& camera = config_.camera;
  const NoiseModel& noise = config_.noise;
  const double wrap_m = config_.UnambiguousRangeM();
  RangeImage image(camera.width, camera.height, /*with_intensity=*/true);
  std::normal_distribution<double> standard_normal(0.0, 1.0);
  for (int i = 0; i < camera.PixelCount(); ++i) {
    const Eigen::Vector3d& ray_sensor = unit_rays_sensor_[i];
    const PixelReturn ret = CastPixel(scene, config_, T_world_sensor, ray_sensor);
    if (!ret.hit) continue;  // range stays NaN, intensity 0: no return at all
    image.intensity[i] = static_cast<float>(std::min(ret.intensity, noise.max_intensity));
    if (!noise.IntensityInWindow(ret.intensity)) continue;  // too dark or saturated
    double measured_m = ret.range_m;
    if (config_.with_noise) {
      if (config_.with_bias) measured_m += noise.Bias(ret.intensity);
      measured_m += noise.Sigma(ret.intensity, ret.range_m) * standard_normal(rng_);
    }
    // Phase ToF only measures the phase: the range is known modulo c/(2f).
    measured_m = std::fmod(measured_m, wrap_m);
    if (measured_m < 0) measured_m += wrap_m;
    image.range_m[i] = static_cast<float>(ToRangeKind(camera, measured_m, ray_sensor));
  }
  return image;
}

RangeImage RenderIdeal(const Scene& scene, const CameraModel& camera,
                       const Eigen::Isometry3d& T_world_sensor, const Dp200Config& sensor) {
  RangeImage image(camera.width, camera.height, /*with_intensity=*/true);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector3d ray_sensor = camera.UnitRay(u, v);
      const PixelReturn ret = CastPixel(scene, sensor, T_world_sensor, ray_sensor);
      if (!ret.hit) continue;
      const int i = image.Index(u, v);
      image.intensity[i] = static_cast<float>(ret.intensity);
      image.range_m[i] = static_cast<float>(ToRangeKind(camera, ret.range_m, ray_sensor));
    }
  }
  return image;
}

}  // namespace sightline::core::sim
