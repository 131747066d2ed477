#include "core/motion_prior.hpp"

#include <algorithm>
#include <cmath>

#include "core/se3.hpp"

namespace sightline::core {

namespace {
// The prior follows the capture times only when an interval differs clearly from the last one:
// timestamp jitter must not modulate the prediction.
constexpr double kMinIntervalChange = 0.25;
constexpr double kMaxIntervalRatio = 10;  // beyond this the last motion says little
}  // namespace

Eigen::Isometry3d PredictPose(const TrackerMotionState& state, bool constant_velocity,
                              int64_t t_capture_ns) {
  if (!constant_velocity) return state.T_world_last;
  const int64_t interval_ns = t_capture_ns - state.last_capture_ns;
  if (state.last_interval_ns > 0 && interval_ns > 0) {
    const double ratio =
        static_cast<double>(interval_ns) / static_cast<double>(state.last_interval_ns);
    if (std::abs(ratio - 1) > kMinIntervalChange)
      return state.T_world_last *
             ExpSE3(std::min(ratio, kMaxIntervalRatio) * LogSE3(state.T_last_motion));
  }
  return state.T_world_last * state.T_last_motion;
}

TrackerMotionState AdvancedMotion(TrackerMotionState state, const TrackedFrame& frame,
                                  int64_t interval_ns) {
  state.T_last_motion = frame.tracked ? state.T_world_last.inverse() * frame.T_world_sensor
                                      : Eigen::Isometry3d::Identity();
  state.last_interval_ns = frame.tracked ? interval_ns : 0;
  state.last_tracked = frame.tracked;
  state.last_inlier_ratio = frame.tracked ? InlierRatio(frame.icp) : 0.0;
  state.T_world_last = frame.T_world_sensor;
  state.last_capture_ns = frame.t_capture_ns;
  return state;
}

}  // namespace sightline::core
