// Refinement against the map of all frames (core/map_refinement.hpp) on simulated sequences with
// known truth: scattered poses are pulled back, right ones stay, a blind frame is refused, a run
// that comes back closes on its start, and the thread count does not change the result.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

#include "core/map_refinement.hpp"
#include "core/range_correction.hpp"
#include "core/se3.hpp"
#include "core/sim/dp200_simulator.hpp"
#include "core/sim/scenes.hpp"
#include "core/sim/sim_trajectories.hpp"
#include "core/tracker.hpp"

namespace sightline::core {
namespace {

struct Sequence {
  sim::Dp200Config sensor;
  std::vector<RangeImage> images;
  std::vector<Eigen::Isometry3d> truth;  // world = the first frame's sensor frame
};

// The robot run's first `frames` frames in the furnished room, range-corrected as the robot does.
Sequence Capture(int frames, uint64_t seed) {
  Sequence s;
  s.sensor.exposure = 3.0;
  s.sensor.seed = seed;
  sim::Dp200Simulator dp200(s.sensor);
  const sim::Scene room = sim::FurnishedRoom();
  Trajectory truth = sim::RobotRunTrajectory();
  truth.resize(frames);
  for (const StampedPose& p : truth) {
    RangeImage image = CorrectRange(dp200.Capture(room, p.T_world_sensor), s.sensor.noise).image;
    image.t_capture_ns = static_cast<int64_t>(std::llround(p.t_s * 1e9));
    s.images.push_back(std::move(image));
    s.truth.push_back(truth.front().T_world_sensor.inverse() * p.T_world_sensor);
  }
  return s;
}

std::vector<RefinementFrame> Frames(const Sequence& s,
                                    const std::vector<Eigen::Isometry3d>& poses) {
  std::vector<RefinementFrame> frames;
  for (size_t i = 0; i < s.images.size(); ++i) frames.push_back({s.images[i], poses[i], true});
  return frames;
}

double MeanError(const Sequence& s, const std::vector<RefinementFrame>& frames) {
  double sum = 0;
  for (size_t i = 0; i < frames.size(); ++i)
    sum += (frames[i].T_world_sensor.translation() - s.truth[i].translation()).norm();
  return sum / frames.size();
}

MapRefinementConfig Config(int passes) {
  // Every sequence here is the simulator's 64x64 DP200, which the tracker does not halve.
  MapRefinementConfig config = MapRefinementConfigFor(
      DefaultTrackerConfig(), sim::Dp200Config{}.camera, sim::Dp200Config{}.noise);
  config.passes = passes;
  return config;
}

TEST(MapRefinement, ScatteredPosesArePulledBackToWhereTheirSurfacesAgree) {
  // Every frame but the first (the world) is put 1 cm off in a random direction and turned by
  // 0.3 deg: as if each had its own small tracking error. The map of all frames is blurred by
  // them, but their errors are independent, so each frame's surfaces agree best with the rest
  // where it really was.
  const Sequence s = Capture(30, 1);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0, 1);
  std::vector<Eigen::Isometry3d> poses = s.truth;
  for (size_t i = 1; i < poses.size(); ++i) {
    const Eigen::Vector3d t = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized() * 0.01;
    const Eigen::Vector3d w =
        Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized() * 0.3 * M_PI / 180;
    poses[i] = poses[i] * MakePose(t, w);
  }
  std::vector<RefinementFrame> frames = Frames(s, poses);
  const double before_m = MeanError(s, frames);
  const MapRefinementResult result =
      RefineAgainstMap(s.sensor.camera, s.sensor.noise, Config(5), &frames);
  ASSERT_TRUE(result.ok()) << result.error;
  const double after_m = MeanError(s, frames);
  std::printf("scattered by 1 cm: mean error %.2f mm -> %.2f mm after %zu passes\n",
              1000 * before_m, 1000 * after_m, result.passes.size());
  EXPECT_LT(after_m, 0.4 * before_m);
  EXPECT_TRUE(frames[0].T_world_sensor.isApprox(poses[0]));  // the world's frame is not moved
  EXPECT_GT(result.passes.front().realigned, 25);
}

TEST(MapRefinement, RightPosesStayNearlyPutAndABlindFrameIsRefused) {
  // Poses at the truth move only by what the noise of 64x64 frames lets the map tell (measured:
  // 1.4 mm mean, 3.2 mm worst after 3 passes). A frame whose every pixel saturated has nothing to
  // pair: refused and left where it was (1 cm off here); it adds nothing to the map. (A frame
  // tracked 20 cm off, fused with the others, spoils them: 3.1 mm mean, 4.6 mm worst; the CLI
  // leaves out frames the tracker did not track.)
  const Sequence s = Capture(20, 2);
  std::vector<Eigen::Isometry3d> poses = s.truth;
  poses[15] = poses[15] * MakePose({0.01, 0, 0}, {0, 0, 0});
  std::vector<RefinementFrame> frames = Frames(s, poses);
  std::fill(frames[15].image.range_m.begin(), frames[15].image.range_m.end(), kInvalidRange);
  const MapRefinementResult result =
      RefineAgainstMap(s.sensor.camera, s.sensor.noise, Config(3), &frames);
  ASSERT_TRUE(result.ok()) << result.error;
  EXPECT_EQ(result.passes[0].refused, 1);
  EXPECT_TRUE(frames[15].T_world_sensor.isApprox(poses[15]));
  double sum_m = 0, worst_m = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    if (i == 15) continue;
    const double e = (frames[i].T_world_sensor.translation() - s.truth[i].translation()).norm();
    sum_m += e;
    worst_m = std::max(worst_m, e);
  }
  std::printf("poses at the truth: moved off it by %.2f mm mean, %.2f mm worst\n",
              1000 * sum_m / 19, 1000 * worst_m);
  EXPECT_LT(sum_m / 19, 0.002);
  EXPECT_LT(worst_m, 0.004);
}

TEST(MapRefinement, ARunThatComesBackIsMadeConsistentWhereItCloses) {
  // Sideways 2 cm a frame for 20 frames and back: the paper's tracker (frame to frame, no prior)
  // drifts on the way, so its last frames put the room's surfaces elsewhere than its first
  // frames, which saw the same view. The map of all frames holds both; refined against it, the
  // end moves back towards the start, and the error of the run's last frame falls.
  Sequence s;
  s.sensor.exposure = 3.0;
  s.sensor.seed = 3;
  sim::Dp200Simulator dp200(s.sensor);
  const sim::Scene room = sim::FurnishedRoom();
  for (int k = 0; k <= 40; ++k) {
    const double x_m = 0.02 * (k <= 20 ? k : 40 - k);
    const Eigen::Isometry3d T = MakePose({x_m, 0, 0}, {0, 0.004 * (k <= 20 ? k : 40 - k), 0});
    RangeImage image = CorrectRange(dp200.Capture(room, T), s.sensor.noise).image;
    image.t_capture_ns = static_cast<int64_t>(k * 150e6);
    s.images.push_back(std::move(image));
    s.truth.push_back(T);
  }
  Tracker tracker(s.sensor.camera, s.sensor.noise, PaperTrackerConfig());
  std::vector<RefinementFrame> frames;
  for (const RangeImage& image : s.images) {
    const TrackedFrame f = tracker.Track(image);
    frames.push_back({image, f.T_world_sensor, f.tracked});
  }
  auto end_error = [&] {
    return (frames.back().T_world_sensor.translation() - s.truth.back().translation()).norm();
  };
  const double before_m = end_error(), mean_before_m = MeanError(s, frames);
  const MapRefinementResult result =
      RefineAgainstMap(s.sensor.camera, s.sensor.noise, Config(5), &frames);
  ASSERT_TRUE(result.ok()) << result.error;
  std::printf(
      "there and back, the paper's tracker: last frame %.2f mm -> %.2f mm, mean %.2f mm "
      "-> %.2f mm\n",
      1000 * before_m, 1000 * end_error(), 1000 * mean_before_m, 1000 * MeanError(s, frames));
  // The end closes on the start; the drift between does not go away (the mean error stays within
  // a few percent): the map says where frames agree, not where the truth is.
  EXPECT_LT(end_error(), 0.6 * before_m);
  EXPECT_LT(MeanError(s, frames), 1.1 * mean_before_m);
}

TEST(MapRefinement, AFrameSeenTwiceFromOnePoseStaysPutOnceItsOwnOffsetIsTakenOut) {
  // The map resamples a frame's surface on the voxel grid, so a frame aligned to a map of itself
  // alone does not come out at the identity (2.7 mm here, a corridor frame at 64x64). Two copies of
  // one frame at one pose make the same map as one: with the offset taken out the copy that may
  // move stays exactly where it is; without, it moves by the offset.
  sim::Dp200Config sensor;
  sensor.exposure = 3.0;
  sensor.seed = 3;
  sim::Dp200Simulator dp200(sensor);
  const Eigen::Isometry3d T = sim::ForwardTrajectory(0.05, 30)[10].T_world_sensor;
  const RangeImage image = CorrectRange(dp200.Capture(sim::Corridor(), T), sensor.noise).image;
  const std::vector<RefinementFrame> twice = {{image, T, true}, {image, T, true}};
  std::vector<RefinementFrame> with = twice, without = twice;
  MapRefinementConfig config = Config(1);
  ASSERT_TRUE(RefineAgainstMap(sensor.camera, sensor.noise, config, &with).ok());
  config.subtract_self_offset = false;
  ASSERT_TRUE(RefineAgainstMap(sensor.camera, sensor.noise, config, &without).ok());
  const double with_m = (with[1].T_world_sensor.translation() - T.translation()).norm();
  const double without_m = (without[1].T_world_sensor.translation() - T.translation()).norm();
  std::printf("a frame twice from one pose: moved %.4f mm with its offset out, %.2f mm without\n",
              1000 * with_m, 1000 * without_m);
  EXPECT_LT(with_m, 1e-6);
  EXPECT_GT(without_m, 5e-4);
}

TEST(MapRefinement, TwoThreadsGiveTheSameResultAndUnusedFramesStayPut) {
  const Sequence s = Capture(12, 4);
  std::vector<Eigen::Isometry3d> poses = s.truth;
  for (size_t i = 1; i < poses.size(); ++i)
    poses[i] = poses[i] * MakePose({0.005, 0, 0}, {0, 0, 0});
  std::vector<RefinementFrame> one = Frames(s, poses);
  one[5].use = false;
  std::vector<RefinementFrame> two = one;
  MapRefinementConfig config = Config(2);
  ASSERT_TRUE(RefineAgainstMap(s.sensor.camera, s.sensor.noise, config, &one).ok());
  config.threads = 2;
  ASSERT_TRUE(RefineAgainstMap(s.sensor.camera, s.sensor.noise, config, &two).ok());
  for (size_t i = 0; i < one.size(); ++i)
    EXPECT_EQ(one[i].T_world_sensor.matrix(), two[i].T_world_sensor.matrix()) << i;
  EXPECT_EQ(one[5].T_world_sensor.matrix(), poses[5].matrix());
  EXPECT_FALSE(one[6].T_world_sensor.isApprox(poses[6]));
}

TEST(MapRefinement, BadInputIsRefusedAndNothingMoves) {
  const Sequence s = Capture(3, 5);
  std::vector<Eigen::Isometry3d> poses = s.truth;
  poses[2] = poses[2] * MakePose({0.005, 0, 0}, {0, 0, 0});
  std::vector<RefinementFrame> frames = Frames(s, poses);
  frames[1].image = Downsample2x(frames[1].image, 0.03f);
  MapRefinementResult result =
      RefineAgainstMap(s.sensor.camera, s.sensor.noise, Config(2), &frames);
  EXPECT_FALSE(result.ok());
  EXPECT_NE(result.error.find("frame 1 is 32x32"), std::string::npos) << result.error;
  for (size_t i = 0; i < frames.size(); ++i)
    EXPECT_EQ(frames[i].T_world_sensor.matrix(), poses[i].matrix());
  frames = Frames(s, poses);
  MapRefinementConfig config = Config(2);
  config.threads = 3;
  result = RefineAgainstMap(s.sensor.camera, s.sensor.noise, config, &frames);
  EXPECT_FALSE(result.ok());
  EXPECT_EQ(frames[2].T_world_sensor.matrix(), poses[2].matrix());
}

}  // namespace
}  // namespace sightline::core
