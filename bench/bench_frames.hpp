#pragma once
// Simulator frames shared by the benchmarks: core::sim::FurnishedRoom() seen by the DP200
// simulator at exposure 3 (the room's surfaces then fall in the sensor's usable intensity band),
// with the robot's range correction applied, as frames reach the tracker.
#include <cstdint>
#include <vector>

#include "core/camera_model.hpp"
#include "core/range_correction.hpp"
#include "core/range_image.hpp"
#include "core/se3.hpp"
#include "core/sim/dp200_simulator.hpp"
#include "core/sim/scenes.hpp"

namespace sightline::bench {

inline constexpr double kRoomExposure = 3.0;

// The default 64x64 DP200 camera scaled to width x height: fx = fy = 0.96 * width keeps the
// DP200's ~55 deg horizontal field of view (64 px -> 61.44 px, the default is 61.5).
inline core::CameraModel ScaledCamera(int width, int height) {
  core::CameraModel camera;
  camera.width = width;
  camera.height = height;
  camera.fx = camera.fy = 0.96 * width;
  camera.cx = (width - 1) / 2.0;
  camera.cy = (height - 1) / 2.0;
  return camera;
}

inline core::sim::Dp200Config SensorConfig(const core::CameraModel& camera, uint64_t seed,
                                           bool with_noise = true) {
  core::sim::Dp200Config config;
  config.camera = camera;
  config.exposure = kRoomExposure;
  config.with_noise = with_noise;
  config.seed = seed;
  return config;
}

// Captures of the room from each pose in T_world_sensors, range-corrected (paper §2.2).
inline std::vector<core::RangeImage> RenderRoom(const core::sim::Dp200Config& sensor,
                                                const std::vector<Eigen::Isometry3d>& poses) {
  static const core::sim::Scene room = core::sim::FurnishedRoom(/*seed=*/7);
  core::sim::Dp200Simulator dp200(sensor);
  std::vector<core::RangeImage> frames;
  frames.reserve(poses.size());
  for (const Eigen::Isometry3d& T_world_sensor : poses)
    frames.push_back(core::CorrectRange(dp200.Capture(room, T_world_sensor), sensor.noise).image);
  return frames;
}

inline Eigen::Isometry3d Translation(double x_m, double y_m, double z_m) {
  return core::MakePose({x_m, y_m, z_m}, Eigen::Vector3d::Zero());
}

}  // namespace sightline::bench
