#pragma once
// Sensor trajectories for the simulated experiments of the paper (§4). Poses are T_world_sensor in
// the camera-convention world frame (x right, y down, z forward); time t_s starts at 0.
#include <optional>
#include <string_view>

#include "core/trajectory.hpp"

namespace sightline::core::sim {

// `frames` identity poses at `rate_hz` (the stationary-sensor RMS experiment).
Trajectory StationaryTrajectory(int frames = 50, double rate_hz = 3.0);
// Sideways motion: frame k at x = k * step_m (m), no rotation.
Trajectory LateralTrajectory(double step_m, int frames, double rate_hz = 1 / 0.15);
// Motion along the line of sight: frame k at z = k * step_m (m), no rotation.
Trajectory ForwardTrajectory(double step_m, int frames, double rate_hz = 1 / 0.15);
// The paper's robot run in FurnishedRoom(): 150 frames at 3 Hz; from identity, stop, drive 1.2 m
// forward (+z) at 5 cm/frame, turn right 90 deg in place at 3 deg/frame, drive 0.8 m (+x), turn
// left 120 deg, stop. 2.0 m of path; planar: rotation about world y, translation in x-z only.
Trajectory RobotRunTrajectory();
// "stationary" | "lateral" (2 cm steps, 30 frames) | "forward" (5 cm steps, 30 frames) |
// "robot-run"; nullopt for any other name.
std::optional<Trajectory> TrajectoryByName(std::string_view name);

}  // namespace sightline::core::sim
