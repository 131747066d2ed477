#pragma once
// Canesta DP200 time-of-flight sensor simulator (paper §2): ray-casts a Scene per pixel, models
// received intensity, the valid intensity window (too dark / saturated), intensity-dependent bias
// and noise, and phase wrapping at the unambiguous range c / (2 f).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <random>
#include <vector>

#include "core/camera_model.hpp"
#include "core/noise_model.hpp"
#include "core/range_image.hpp"
#include "core/sim/dp200_noise_model.hpp"
#include "core/sim/scene.hpp"

namespace sightline::core::sim {

inline constexpr double kSpeedOfLightMps = 299792458.0;
// Received intensity of albedo 0.7 seen perpendicularly at 1 m, exposure 1: the gain is set by it.
inline constexpr double kReferenceIntensity = 250.0;
inline constexpr double kDp200IntensityGain = kReferenceIntensity / 0.7;  // DP200 units * m^2
// Rays are cast this far (m); beyond it nothing returns enough light to matter.
inline constexpr double kMaxRayLengthM = 100.0;

struct Dp200Config {
  CameraModel camera;                           // default 64x64, RangeKind::kRadial
  double exposure = 1.0;                        // relative exposure time: intensity scales with it
  double modulation_frequency_hz = 20e6;        // unambiguous range c/(2f) = 7.49 m; ranges wrap
  double intensity_gain = kDp200IntensityGain;  // I = gain * albedo * cos(inc) * exposure / r^2
  bool with_noise = true;                // false: exact range, no bias, no noise (window kept)
  bool with_bias = true;                 // add bias(I) to the range (only with noise)
  NoiseModel noise = Dp200NoiseModel();  // sigma(I), bias(I), valid intensity window
  uint64_t seed = 1;                     // seeds the simulator's own generator

  // Range (m) at which the phase wraps: c / (2 f).
  double UnambiguousRangeM() const { return kSpeedOfLightMps / (2.0 * modulation_frequency_hz); }
};

// Received intensity (DP200 units) of a surface with `albedo` at radial range `range_m` seen at
// incidence cosine `cos_incidence`: gain * albedo * cos * exposure / r^2.
double ReceivedIntensity(const Dp200Config& sensor, double albedo, double cos_incidence,
                         double range_m);

class Dp200Simulator {
 public:
  // Precondition: config.camera.IsValid() and config.noise.Validate() is empty.
  explicit Dp200Simulator(Dp200Config config);

  // One capture of `scene` from T_world_sensor (sensor frame -> world). Pixels with no hit or an
  // intensity outside [min_intensity, max_intensity] are NaN; otherwise range = true range +
  // bias(I) + N(0, sigma(I)), wrapped modulo c/(2f), in the camera's range kind (m). Intensity is
  // filled (0 where nothing is hit, saturated pixels clamped to max_intensity); t_capture_ns is 0
  // for the caller to set. Advances the simulator's generator.
  RangeImage Capture(const Scene& scene, const Eigen::Isometry3d& T_world_sensor);

  const Dp200Config& config() const { return config_; }

 private:
  Dp200Config config_;
  std::vector<Eigen::Vector3d> unit_rays_sensor_;  // per pixel, row-major, built once
  std::mt19937_64 rng_;
};

// Ideal render: exact range (camera's range kind, m) wherever a ray hits, no noise, bias,
// validity window or wrapping; intensity is the unclamped received intensity of `sensor`
// (0 where nothing is hit). Ground truth for tests; `sensor.camera` is ignored in favour of
// `camera`.
RangeImage RenderIdeal(const Scene& scene, const CameraModel& camera,
                       const Eigen::Isometry3d& T_world_sensor, const Dp200Config& sensor = {});

}  // namespace sightline::core::sim
