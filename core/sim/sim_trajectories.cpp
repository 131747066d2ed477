#include "core/sim/sim_trajectories.hpp"

#include <cmath>
#include <numbers>

namespace sightline::core::sim {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Frame k of a straight-line trajectory from the origin with `step_world` per frame.
Trajectory StraightTrajectory(const Eigen::Vector3d& step_world, int frames, double rate_hz) {
  Trajectory trajectory;
  trajectory.reserve(frames);
  for (int k = 0; k < frames; ++k) {
    StampedPose pose;
    pose.t_s = k / rate_hz;
    pose.T_world_sensor.translation() = k * step_world;
    trajectory.push_back(pose);
  }
  return trajectory;
}

// A piece of the robot run: `frames` increments of `step_m` along the heading, then of `turn_deg`
// about world +y (positive turns the view from +z toward +x, i.e. to the right).
struct RunSegment {
  int frames;
  double step_m;
  double turn_deg;
};

}  // namespace

Trajectory StationaryTrajectory(int frames, double rate_hz) {
  return StraightTrajectory(Eigen::Vector3d::Zero(), frames, rate_hz);
}

Trajectory LateralTrajectory(double step_m, int frames, double rate_hz) {
  return StraightTrajectory(Eigen::Vector3d(step_m, 0, 0), frames, rate_hz);
}

Trajectory ForwardTrajectory(double step_m, int frames, double rate_hz) {
  return StraightTrajectory(Eigen::Vector3d(0, 0, step_m), frames, rate_hz);
}

Trajectory RobotRunTrajectory() {
  constexpr double kRateHz = 3.0;
  // 15 cm/s at 3 Hz = 5 cm per frame; 149 increments after the identity frame 0. Turns are where
  // the paper's estimates became unstable, so they are long and in front of sparse geometry.
  constexpr RunSegment kSegments[] = {
      {9, 0, 0},      // stand still
      {24, 0.05, 0},  // 1.2 m forward into the room
      {6, 0, 0},      // stop
      {30, 0, 3},     // turn right 90 deg in place
      {6, 0, 0},      // stop
      {16, 0.05, 0},  // 0.8 m toward the right wall
      {6, 0, 0},      // stop
      {40, 0, -3},    // turn left 120 deg in place
      {12, 0, 0},     // stop
  };
  Trajectory trajectory;
  trajectory.reserve(150);
  double heading_rad = 0;
  Eigen::Vector3d position_world = Eigen::Vector3d::Zero();
  trajectory.push_back(StampedPose{});
  for (const RunSegment& segment : kSegments) {
    for (int k = 0; k < segment.frames; ++k) {
      heading_rad += segment.turn_deg * kDegToRad;
      // The sensor looks along its +z; rotated about y by the heading that is (sin, 0, cos).
      position_world +=
          segment.step_m * Eigen::Vector3d(std::sin(heading_rad), 0, std::cos(heading_rad));
      StampedPose pose;
      pose.t_s = static_cast<double>(trajectory.size()) / kRateHz;
      pose.T_world_sensor.linear() =
          Eigen::AngleAxisd(heading_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
      pose.T_world_sensor.translation() = position_world;
      trajectory.push_back(pose);
    }
  }
  return trajectory;
}

std::optional<Trajectory> TrajectoryByName(std::string_view name) {
  if (name == "stationary") return StationaryTrajectory();
  if (name == "lateral") return LateralTrajectory(/*step_m=*/0.02, /*frames=*/30);
  if (name == "forward") return ForwardTrajectory(/*step_m=*/0.05, /*frames=*/30);
  if (name == "robot-run") return RobotRunTrajectory();
  return std::nullopt;
}

}  // namespace sightline::core::sim
