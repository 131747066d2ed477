#include "robot_agent/sim_source.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/sim/scenes.hpp"
#include "core/sim/sim_trajectories.hpp"

namespace sightline::agent {
namespace {

core::sim::Dp200Config SimConfig() {
  core::sim::Dp200Config config;  // the DP200: 64x64 radial, its noise model
  config.exposure = kSimExposure;
  config.seed = kSimSeed;
  return config;
}

}  // namespace

SimSource::SimSource(int max_frames, int start_index, bool ping_pong)
    : spec_(ping_pong ? "sim-loop" : "sim"),
      ping_pong_(ping_pong),
      scene_(core::sim::FurnishedRoom()),
      trajectory_(core::sim::RobotRunTrajectory()),
      simulator_(SimConfig()) {
  sensor_.name = "dp200-sim";
  sensor_.camera = simulator_.config().camera;
  sensor_.noise = simulator_.config().noise;
  const int total = static_cast<int>(trajectory_.size());
  if (ping_pong_)
    frame_count_ = max_frames > 0 ? max_frames : std::numeric_limits<int>::max();
  else
    frame_count_ = max_frames > 0 ? std::min(max_frames, total) : total;
  // The generator advances per capture: replay the skipped ones to land on the same state.
  const int skip = std::clamp(start_index, 0, frame_count_);
  for (int i = 0; i < skip; ++i) Capture(i);
  next_ = skip;
}

core::RangeImage SimSource::Capture(int index) {
  if (!ping_pong_) {
    const core::StampedPose& pose = trajectory_[static_cast<size_t>(index)];
    core::RangeImage image = simulator_.Capture(scene_, pose.T_world_sensor);
    image.t_capture_ns = std::llround(pose.t_s * 1e9);
    return image;
  }
  const int n = static_cast<int>(trajectory_.size());
  const int period = 2 * (n - 1);
  const int m = index % period;
  const core::StampedPose& pose = trajectory_[static_cast<size_t>(m < n ? m : period - m)];
  core::RangeImage image = simulator_.Capture(scene_, pose.T_world_sensor);
  image.t_capture_ns = std::llround(index * (trajectory_[1].t_s - trajectory_[0].t_s) * 1e9);
  return image;
}

SourceFrame SimSource::Next() {
  if (next_ >= frame_count_) return {};
  SourceFrame frame;
  frame.image = Capture(next_++);
  return frame;
}

}  // namespace sightline::agent
