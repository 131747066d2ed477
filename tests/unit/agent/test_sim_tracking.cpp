// The agent's own simulated robot run (--source sim), filtered as the agent sends it (validity
// window and bias correction), tracked by the default tracker with and without the map: the
// frames a service session gets from `sightline-agent --source sim`. Frame-to-model once slid
// 8 cm sideways at frame 29 here (a coarse pyramid level that constrained only the depth and the
// tilts moved along the free directions) and never came back: 19 cm ATE over 40 frames, 45 cm
// over 60.
#include <gtest/gtest.h>

#include <cstdio>

#include "core/frame_filter.hpp"
#include "core/sim/sim_trajectories.hpp"
#include "core/tracker.hpp"
#include "core/trajectory_metrics.hpp"
#include "robot_agent/sim_source.hpp"

namespace sightline::agent {
namespace {

double AteOfTheAgentsRobotRun(const core::TrackerConfig& config, int frames) {
  SimSource source(frames, 0, /*ping_pong=*/false);
  core::FrameFilter filter(core::FrameFilterConfig{}, source.Sensor().noise);
  core::Tracker tracker(source.Sensor().camera, source.Sensor().noise, config);
  core::Trajectory truth = core::sim::RobotRunTrajectory();
  truth.resize(static_cast<size_t>(frames));
  core::Trajectory estimate;
  for (int i = 0; i < frames; ++i) {
    const SourceFrame frame = source.Next();
    EXPECT_TRUE(frame.image) << frame.error;
    if (!frame.image) return 1e9;
    const core::TrackedFrame tracked = tracker.Track(filter.Apply(*frame.image).image);
    estimate.push_back({truth[static_cast<size_t>(i)].t_s, tracked.T_world_sensor});
  }
  const core::TrajectoryEvaluation evaluation = core::EvaluateTrajectory(truth, estimate);
  EXPECT_TRUE(evaluation.ok()) << evaluation.error;
  return evaluation.errors.ate_rmse_m;
}

TEST(AgentSimRun, TrackedWithinMillimetresWithAndWithoutTheMap) {
  core::TrackerConfig no_model = core::DefaultTrackerConfig();
  no_model.model = false;
  const double with_map = AteOfTheAgentsRobotRun(core::DefaultTrackerConfig(), 60);
  const double without_map = AteOfTheAgentsRobotRun(no_model, 60);
  std::printf("agent's sim robot run, 60 frames: ATE %.2f mm with the map, %.2f mm without\n",
              1000 * with_map, 1000 * without_map);
  EXPECT_LT(with_map, 0.01);  // measured 2.3 mm (451 mm before the coarse-level projection)
  EXPECT_LT(without_map, 0.01);
}

}  // namespace
}  // namespace sightline::agent
