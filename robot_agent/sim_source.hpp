#pragma once
// `--source sim`: the paper's robot run simulated in the furnished room, exactly what
// `sightline simulate --scene room --trajectory robot-run` captures (64x64 DP200, exposure 3,
// noise seed 1, 150 frames at 3 Hz), but straight into the agent instead of PNG files.
#include <string>

#include "core/sim/dp200_simulator.hpp"
#include "core/sim/scene.hpp"
#include "core/trajectory.hpp"
#include "robot_agent/frame_source.hpp"

namespace sightline::agent {

// The exposure `sightline simulate` uses by default (clients/cli/cmd_simulate.cpp), so the
// agent's frames match a simulated dataset of the same run.
inline constexpr double kSimExposure = 3.0;
inline constexpr uint64_t kSimSeed = 1;

class SimSource : public FrameSource {
 public:
  // max_frames > 0 limits the run; start_index > 0 resumes it: the frames before are simulated
  // and discarded, so frame k has the same noise as in an uninterrupted run.
  // `ping_pong` (`--source sim-loop`): the run is driven forth and back (frames 0..149, 148..0,
  // 1..149, ...) at 3 Hz for as many frames as max_frames asks (endless with 0), so long
  // sessions keep a smooth motion; frame k is captured at k / 3 s.
  SimSource(int max_frames, int start_index, bool ping_pong = false);

  const io::SensorDescription& Sensor() const override { return sensor_; }
  int FrameCount() const override { return frame_count_; }
  int NextIndex() const override { return next_; }
  SourceFrame Next() override;
  double NativeRateHz() const override { return 3.0; }
  const std::string& Spec() const override { return spec_; }

 private:
  core::RangeImage Capture(int index);

  std::string spec_ = "sim";
  bool ping_pong_ = false;
  core::sim::Scene scene_;
  core::Trajectory trajectory_;
  core::sim::Dp200Simulator simulator_;
  io::SensorDescription sensor_;
  int frame_count_ = 0;
  int next_ = 0;
};

}  // namespace sightline::agent
