#pragma once
// The motion prior (core/tracker.hpp): where a new frame starts its alignment, and the motion the
// state carries on after each frame.
#include <Eigen/Geometry>
#include <cstdint>

#include "core/tracker_state.hpp"

namespace sightline::core {

// The start pose of a frame captured at t_capture_ns: the newest pose (the paper) or, with
// `constant_velocity`, the newest pose moved on by the last motion, scaled to the new capture
// interval where that differs clearly from the last one (dropped frames, a stalled sensor).
Eigen::Isometry3d PredictPose(const TrackerMotionState& state, bool constant_velocity,
                              int64_t t_capture_ns);

// `state` after `frame` (captured interval_ns after the newest one; 0 = unknown) took the pose
// frame.T_world_sensor: the motion since the newest frame when the frame was tracked, none
// otherwise, and the frame as the newest one.
TrackerMotionState AdvancedMotion(TrackerMotionState state, const TrackedFrame& frame,
                                  int64_t interval_ns);

}  // namespace sightline::core
